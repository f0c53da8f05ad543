//! The demo scene: the task's demonstration replayed whole by each
//! integrator; the particles compared every 30th frame and the verdicts.

use glam::Vec3;

use super::measure::{Bound, Measure, worst_chamfer};
use super::scene::FidelityError;
use crate::episode::demo::Demo;
use crate::episode::replay::replay;
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;

/// Frames between compared frames.
const EVERY: usize = 30;

/// What a replay gives: the compared frames' positions and the verdict.
pub struct Replayed {
    /// Positions at frames 0, 30, 60, ... and the last frame.
    pub frames: Vec<Vec<Vec3>>,
    /// The task's verdict.
    pub success: bool,
}

/// Replays `demo` (whose initial state is `initial`) in `task`'s scene with `config`.
pub fn run(
    task: &Task,
    demo: &Demo,
    initial: &crate::sim::body::ParticleState,
    config: SimulatorConfig,
) -> Result<Replayed, FidelityError> {
    let episode = replay(task, initial.clone(), &demo.commands, config).map_err(|e| {
        FidelityError::Scene {
            scene: "demo",
            why: format!("{}: {e}", config.integrator),
        }
    })?;
    let last = episode.history.len().saturating_sub(1);
    let frames = episode
        .history
        .iter()
        .enumerate()
        .filter(|(f, _)| f % EVERY == 0 || *f == last)
        .map(|(_, x)| x.clone())
        .collect();
    Ok(Replayed {
        frames,
        success: episode.outcome.success(),
    })
}

/// The worst compared frame's Chamfer distance, at most 3 % of the extent, and the same verdict.
pub fn compare(candidate: &Replayed, reference: &Replayed, extent: f64) -> Vec<Measure> {
    let worst = worst_chamfer(&candidate.frames, &reference.frames);
    let verdict = |s: bool| s as u8 as f64;
    vec![
        Measure::of_extent(
            "worst Chamfer distance, every 30th frame (m)",
            worst,
            extent,
            0.03,
        ),
        Measure::new(
            "success (1 yes, 0 no)",
            verdict(candidate.success),
            verdict(reference.success),
            Bound::Equal,
        ),
    ]
}
