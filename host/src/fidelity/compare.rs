//! Running the scenes with both integrators and gathering the measures.

use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

use super::measure::{Bound, Measure};
use super::scene::FidelityError;
use super::{SceneKind, demo, drop, hang, lift, perturb, push};
use crate::analysis::chamfer::extent;
use crate::analysis::strain::Strains;
use crate::episode::demo::Demo;
use crate::plugin::Plugin;
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;

/// What to compare on which scenes.
pub struct FidelityConfig<'a> {
    /// The task: its object, scene and demonstration.
    pub task: &'a Task,
    /// The integrator under test and its sub-steps.
    pub candidate: SimulatorConfig,
    /// The integrator it is held to.
    pub reference: SimulatorConfig,
    /// The scenes to run.
    pub scenes: Vec<SceneKind>,
    /// The demonstration and its file, for `demo` and `perturb`.
    pub demo: Option<(&'a Demo, PathBuf)>,
    /// The perturbation plugin, for `perturb`.
    pub plugin: Option<&'a Plugin>,
    /// States made in `perturb`.
    pub seeds: u64,
}

impl FidelityConfig<'_> {
    /// The demonstration and its file, which `scene` needs.
    fn demo(&self, scene: &'static str) -> Result<(&Demo, &PathBuf), FidelityError> {
        self.demo
            .as_ref()
            .map(|(demo, file)| (*demo, file))
            .ok_or(FidelityError::Missing {
                scene,
                what: "the task's demonstration",
            })
    }
}

/// One scene's measures.
#[derive(Clone, Debug, Serialize)]
pub struct SceneReport {
    /// The scene.
    pub scene: SceneKind,
    /// Its measures.
    pub measures: Vec<Measure>,
    /// For `hang` and `perturb`: the strain percentiles (candidate, reference;
    /// `perturb`: medians over the states).
    pub strains: Option<[Strains; 2]>,
    /// Wall seconds of the candidate's and the reference's runs.
    pub seconds: [f64; 2],
}

/// Every scene's measures.
#[derive(Clone, Debug, Serialize)]
pub struct FidelityReport {
    /// The task.
    pub task: String,
    /// Particles of its object.
    pub particles: usize,
    /// The object's extent at rest (bounding-box diagonal, metres).
    pub extent: f64,
    /// The candidate integrator.
    pub candidate: IntegratorKind,
    /// Its sub-steps per frame.
    pub candidate_substeps: usize,
    /// The reference integrator.
    pub reference: IntegratorKind,
    /// Its sub-steps per frame.
    pub reference_substeps: usize,
    /// The scenes.
    pub scenes: Vec<SceneReport>,
    /// Whether every measure is within its bound.
    pub all_within: bool,
}

impl FidelityReport {
    /// The measure furthest past (or nearest to) its bound, with its scene:
    /// the largest gap over limit; a verdict that differs counts as infinite.
    pub fn worst(&self) -> Option<(SceneKind, &Measure)> {
        let ratio = |m: &Measure| match m.bound {
            Bound::Relative(limit) | Bound::OfExtent(limit) => m.gap / limit,
            Bound::Equal if m.within => 0.0,
            Bound::Equal => f64::INFINITY,
        };
        self.scenes
            .iter()
            .flat_map(|s| s.measures.iter().map(move |m| (s.scene, m)))
            .max_by(|a, b| ratio(a.1).total_cmp(&ratio(b.1)))
    }
}

/// The sub-steps a configuration runs with.
fn substeps(config: SimulatorConfig) -> usize {
    config
        .substeps
        .unwrap_or(config.integrator.default_substeps())
}

/// Runs `f` with each configuration (candidate first) and times it.
fn both<T>(
    config: &FidelityConfig,
    mut f: impl FnMut(SimulatorConfig) -> Result<T, FidelityError>,
) -> Result<([T; 2], [f64; 2]), FidelityError> {
    let started = Instant::now();
    let c = f(config.candidate)?;
    let candidate_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    let r = f(config.reference)?;
    Ok(([c, r], [candidate_s, started.elapsed().as_secs_f64()]))
}

/// Runs every scene of `config`.
pub fn run(config: &FidelityConfig) -> Result<FidelityReport, FidelityError> {
    let body = &config.task.body;
    let size = extent(body.rest()) as f64;
    let mut scenes = Vec::new();
    for &scene in &config.scenes {
        let report = |measures, strains, seconds| SceneReport {
            scene,
            measures,
            strains,
            seconds,
        };
        scenes.push(match scene {
            SceneKind::Hang => {
                let ([c, r], s) = both(config, |k| hang::run(body, k))?;
                report(hang::compare(&c, &r), Some([c.strains, r.strains]), s)
            }
            SceneKind::Lift => {
                let ([c, r], s) = both(config, |k| lift::run(body, k))?;
                report(lift::compare(c, r), None, s)
            }
            SceneKind::Drop => {
                let ([c, r], s) = both(config, |k| drop::run(body, k))?;
                report(drop::compare(&c, &r, size), None, s)
            }
            SceneKind::Push => {
                let ([c, r], s) = both(config, |k| push::run(body, k))?;
                report(push::compare(&c, &r, size), None, s)
            }
            SceneKind::Demo => {
                let (demo, file) = config.demo("demo")?;
                let initial = demo
                    .initial_state_for(file, &config.task.spec.name, body)
                    .map_err(|e| FidelityError::Scene {
                        scene: "demo",
                        why: e.to_string(),
                    })?;
                let ([c, r], s) = both(config, |k| demo::run(config.task, demo, &initial, k))?;
                report(demo::compare(&c, &r, size), None, s)
            }
            SceneKind::Perturb => {
                let (_, file) = config.demo("perturb")?;
                let plugin = config.plugin.ok_or(FidelityError::Missing {
                    scene: "perturb",
                    what: "the dynamics plugin",
                })?;
                let ([c, r], s) = both(config, |k| {
                    perturb::run(config.task, file, plugin, config.seeds, k)
                })?;
                let strains = perturb::median_strains(&c).zip(perturb::median_strains(&r));
                report(
                    perturb::compare(&c, &r, size),
                    strains.map(|(c, r)| [c, r]),
                    s,
                )
            }
        });
    }
    let all_within = scenes.iter().flat_map(|s| &s.measures).all(|m| m.within);
    Ok(FidelityReport {
        task: config.task.spec.name.clone(),
        particles: body.len(),
        extent: size,
        candidate: config.candidate.integrator,
        candidate_substeps: substeps(config.candidate),
        reference: config.reference.integrator,
        reference_substeps: substeps(config.reference),
        scenes,
        all_within,
    })
}
