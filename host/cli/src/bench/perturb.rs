//! The perturbation benchmark: states per minute of one strategy on one
//! task, a whole run (plugin calls, physics, files) timed end to end.

use serde::Serialize;
use std::time::Instant;

use crate::pipeline::perturb::Source;
use crate::pipeline::perturb_run::{RunConfig, Shard, run};
use crate::pipeline::progress::ignore;
use crate::plugin::hot_swap::HotPlugin;
use crate::sim::simulator::SimulatorConfig;

/// What one benchmark run measured.
#[derive(Clone, Debug, Serialize)]
pub struct PerturbBenchResult {
    /// The task.
    pub task: String,
    /// The strategy.
    pub strategy: String,
    /// Parallel workers.
    pub workers: usize,
    /// States made.
    pub states: usize,
    /// Wall time of the run, without preparing the source (seconds).
    pub seconds: f64,
    /// States per minute.
    pub states_per_minute: f64,
}

/// Makes `count` states of `source` with `plugin` on `workers` workers into a scratch folder.
pub fn bench(
    source: &Source,
    plugin: &HotPlugin,
    strategy: &str,
    count: u64,
    workers: usize,
    simulator: SimulatorConfig,
) -> Result<PerturbBenchResult, String> {
    let scratch = tempfile::tempdir().map_err(|e| format!("cannot make a scratch folder: {e}"))?;
    let config = RunConfig {
        strategy: strategy.into(),
        count,
        out: scratch.path().join("states"),
        seed_base: None,
        shard: Shard::ALL,
        workers,
        simulator,
        reuse: None,
    };
    let started = Instant::now();
    let summary = run(source, plugin, &config, &ignore).map_err(|e| e.to_string())?;
    let seconds = started.elapsed().as_secs_f64();
    Ok(PerturbBenchResult {
        task: source.task.spec.name.clone(),
        strategy: strategy.into(),
        workers,
        states: summary.written,
        seconds,
        states_per_minute: 60.0 * summary.written as f64 / seconds,
    })
}
