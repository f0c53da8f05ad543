//! The perturb scene: `dynamics` states, each integrator preparing the
//! source and executing the same seeded plan; the states compared.

use glam::Vec3;
use std::path::Path;

use super::measure::{Measure, worst_chamfer};
use super::scene::FidelityError;
use crate::analysis::strain::Strains;
use crate::pipeline::perturb::Source;
use crate::plugin::Plugin;
use crate::sim::simulator::{Simulator, SimulatorConfig};
use crate::task::spec::Task;

/// The states one integrator made, with their strains.
pub struct States {
    /// Final positions of each state, in the object's own order.
    pub positions: Vec<Vec<Vec3>>,
    /// Their strain percentiles.
    pub strains: Vec<Strains>,
}

/// Makes states 0..`seeds` of `task` with `plugin` and `config`, seeded as `perturb` seeds them.
pub fn run(
    task: &Task,
    demo_file: &Path,
    plugin: &Plugin,
    seeds: u64,
    config: SimulatorConfig,
) -> Result<States, FidelityError> {
    let fail = |why: String| FidelityError::Scene {
        scene: "perturb",
        why: format!("{}: {why}", config.integrator),
    };
    let (source, _) = Source::load(
        task.clone(),
        demo_file,
        Some(config.integrator),
        plugin.name(),
        toml::Table::new(),
    )
    .map_err(|e| fail(e.to_string()))?;
    let params = task.spec.strategy_params(plugin.name());
    let a = &task.spec.augmentation;
    let mut sim = Simulator::new(config)?;
    let mut out = States {
        positions: Vec::new(),
        strains: Vec::new(),
    };
    for i in 0..seeds {
        let seed = a.seed_base.wrapping_add(i.wrapping_mul(a.seed_stride));
        let made = source
            .make(plugin, &params, i, seed, &mut sim)
            .map_err(|e| fail(e.to_string()))?;
        let positions: Vec<Vec3> = made.positions.iter().map(|p| Vec3::from(*p)).collect();
        let state = task
            .body
            .state_from_original_order(&positions)
            .map_err(|e| fail(e.to_string()))?;
        out.strains.push(Strains::of(&task.body, &state));
        out.positions.push(positions);
    }
    Ok(out)
}

/// The worst state's Chamfer distance, at most 5 % of the extent.
pub fn compare(candidate: &States, reference: &States, extent: f64) -> Vec<Measure> {
    let worst = worst_chamfer(&candidate.positions, &reference.positions);
    vec![Measure::of_extent(
        "worst state's Chamfer distance (m)",
        worst,
        extent,
        0.05,
    )]
}

/// The median over states of each strain percentile.
pub fn median_strains(states: &States) -> Option<Strains> {
    let median = |f: fn(&Strains) -> f32| {
        let mut v: Vec<f32> = states.strains.iter().map(f).collect();
        v.sort_by(f32::total_cmp);
        v.get(v.len() / 2).copied()
    };
    Some(Strains {
        max: median(|s| s.max)?,
        p99: median(|s| s.p99)?,
        p90: median(|s| s.p90)?,
        p50: median(|s| s.p50)?,
    })
}
