//! `deformgen perturb`: new object states from a perturbation plugin.

use super::progress_bars::StageBars;
use crate::error::chain;
use clap::Args;
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::path::{Path, PathBuf};

use super::plugin_options::PluginOptions;
use super::{default_threads, demo_path, task_path};
use crate::pipeline::perturb::Source;
use crate::pipeline::perturb_run::{RunConfig, Shard, run};
use crate::pipeline::progress::Progress;
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;

/// Where a run's source and plugins come from (`perturb`, `generate`).
#[derive(Debug, Args)]
pub struct SourceOptions {
    /// Source demonstration (default: `<assets>/demos/<task>.json`).
    #[arg(long)]
    pub demo: Option<PathBuf>,
    /// Integrator (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    pub integrator: Option<IntegratorKind>,
    #[command(flatten)]
    pub plugins: PluginOptions,
}

/// Options of `perturb`.
#[derive(Debug, Args)]
pub struct PerturbArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long)]
    task: String,
    /// Plugin name (`dynamics`, `rigid-grid`, `particle-noise`, `kinematic-field`), a library's path, or `iox2:NAME` for a plugin process.
    #[arg(long)]
    strategy: String,
    /// Make states 0 to N-1 (this shard's share of them).
    #[arg(long)]
    count: u64,
    /// Folder for `state_NNNNNN.npy` and `index.jsonl`.
    #[arg(long)]
    out: PathBuf,
    /// Seed of state 0 (default: the task's `augmentation.seed_base`).
    #[arg(long)]
    seed: Option<u64>,
    /// Only indices equal to i modulo n.
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Parallel jobs (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
    #[command(flatten)]
    source: SourceOptions,
    /// Sets a parameter of the strategy's table, as `key=value` (a TOML value), over the task file's.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// A hook for tests: before state N is begun (before its plugin is
    /// asked for), say so on standard error and wait until standard input
    /// closes, so that a swap or a kill lands exactly there.
    #[arg(long, hide = true)]
    hold_before_state: Option<u64>,
}

/// Reads `key=value` pairs (values in TOML syntax) into a table.
fn overrides(pairs: &[String]) -> Result<toml::Table, String> {
    let mut table = toml::Table::new();
    for pair in pairs {
        let Some((key, value)) = pair.split_once('=') else {
            return Err(format!("--set {pair}: write it as key=value"));
        };
        let parsed: toml::Table = toml::from_str(&format!("v = {value}"))
            .map_err(|e| format!("--set {pair}: `{value}` is not a TOML value: {e}"))?;
        table.insert(key.trim().to_string(), parsed["v"].clone());
    }
    Ok(table)
}

/// Loads a task (with `set` merged into plugin `plugin`'s strategy table) and
/// its demonstration, and prepares the source every state starts from.
pub fn load_source(
    assets: &Path,
    task: &str,
    demo: Option<&Path>,
    integrator: Option<IntegratorKind>,
    plugin: &str,
    set: toml::Table,
) -> Result<(Source, SimulatorConfig), String> {
    let task = Task::from_file(&task_path(assets, task)).map_err(|e| chain(&e))?;
    let demo_file = demo.map_or_else(|| demo_path(assets, &task.spec.name), Path::to_path_buf);
    Source::load(task, &demo_file, integrator, plugin, set).map_err(|e| chain(&e))
}

/// Runs `perturb`.
pub fn run_command(assets: &Path, args: &PerturbArgs) -> Result<(), String> {
    let plugin = args
        .source
        .plugins
        .open(&args.strategy, PluginKind::Perturb, "strategy")?;
    let (name, version) = {
        let (current, _) = plugin.for_next_job();
        (current.name().to_string(), current.version().to_string())
    };
    let (source, simulator) = load_source(
        assets,
        &args.task,
        args.source.demo.as_deref(),
        args.source.integrator,
        &name,
        overrides(&args.set)?,
    )?;
    let config = RunConfig {
        strategy: args.strategy.clone(),
        count: args.count,
        out: args.out.clone(),
        seed_base: args.seed,
        shard: args.shard,
        workers: args.workers.unwrap_or_else(default_threads),
        simulator,
        reuse: None,
    };
    println!(
        "perturbing task {} with {} (plugin {name} {version} from {}), states 0..{} shard {}/{}, {} workers",
        source.task.spec.name,
        args.strategy,
        plugin.origin(),
        args.count,
        args.shard.index,
        args.shard.count,
        config.workers
    );
    let bars = StageBars::new(true);
    let progress =
        |event: Progress| super::render_holding(&bars, event, args.hold_before_state, "perturb");
    let summary = run(&source, &plugin, &config, &progress).map_err(|e| chain(&e))?;
    println!(
        "written: {}, already there: {}, failed: {} (retried by a rerun), plugin swaps: {}",
        summary.written,
        summary.skipped,
        summary.failed,
        summary.swaps.len()
    );
    Ok(())
}
