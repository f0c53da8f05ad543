//! The `deformgen` command line.

mod analyze;
mod analyze_gap;
#[cfg(feature = "bench")]
mod bench;
#[cfg(feature = "bench")]
mod bench_ipc;
#[cfg(feature = "bench")]
mod bench_plugins;
#[cfg(feature = "bench")]
mod bench_render;
mod demo;
mod eval;
mod experiment;
mod fidelity;
mod generate;
mod make_splats;
mod named_choice;
mod perturb;
mod plugin_host;
mod plugin_options;
mod png;
mod policy;
mod progress_bars;
mod progress_json;
#[cfg(test)]
mod reference;
mod render;
mod render_splats;
mod replay;
mod serve;
#[cfg(feature = "bench")]
mod spawned;
mod tasks;
mod train;
mod warp;

use crate::error::chain;
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The bundled assets, next to the workspace root.
const BUNDLED_ASSETS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets");

/// deformgen: many physically valid deformable-object demonstrations from one.
#[derive(Debug, Parser)]
#[command(name = "deformgen", version, about)]
struct Cli {
    /// Folder of task, object and demo assets (default: the bundled ones).
    #[arg(long, global = true, env = "DEFORMGEN_ASSETS")]
    assets: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Measure speed.
    #[cfg(feature = "bench")]
    #[command(subcommand)]
    Bench(bench::BenchCommand),
    /// List the bundled tasks.
    Tasks,
    /// Execute a demonstration in its task's scene and judge it.
    Replay(replay::ReplayArgs),
    /// Make a demonstration from a scripted expert's keyframes.
    Demo(demo::DemoArgs),
    /// Make new object states with a perturbation plugin.
    Perturb(perturb::PerturbArgs),
    /// Compare perturbation runs: rigid part and residual against the source, PCA, plots.
    Analyze(analyze::AnalyzeArgs),
    /// From the task's demonstration to training and test datasets: perturb, warp, replay, record.
    Generate(generate::GenerateArgs),
    /// Join the shards of one `generate` run into one dataset.
    Merge(generate::MergeArgs),
    /// Evaluate a policy server in closed loop on held-out states.
    Eval(eval::EvalArgs),
    /// Join the shards of one `eval` run into one summary.
    EvalMerge(eval::EvalMergeArgs),
    /// Run a long-lived host: control service, particle stream, plugins swapped at run time.
    Serve(serve::ServeArgs),
    /// List, load or swap the plugins of a running host.
    Plugins {
        #[command(flatten)]
        host: serve::HostArgs,
        #[command(subcommand)]
        command: serve::PluginsCommand,
    },
    /// Start a job on a running host.
    Job {
        #[command(flatten)]
        host: serve::HostArgs,
        #[command(subcommand)]
        command: serve::JobCommand,
    },
    /// Print a running host's status: plugins and jobs.
    Status(serve::HostArgs),
    /// Stop a running host once its queued jobs are done.
    Stop(serve::HostArgs),
    /// Serve a plugin library out of process, as `iox2:NAME` to the host.
    PluginHost(plugin_host::PluginHostArgs),
    /// Print the layouts of the shared-memory payloads as JSON (for peers' mirrors).
    Schemas,
    /// Render both cameras' images of a demonstration's frame to PNG.
    Render(render::RenderArgs),
    /// Make a task's splat assets (3DGS PLYs) from its scene's geometry.
    MakeSplats(make_splats::MakeSplatsArgs),
    /// Warp a trajectory from a source state to a target state with a warp plugin.
    Warp(warp::WarpArgs),
    /// Compare an integrator against the reference on hang, lift, drop, push, demo and perturb scenes.
    Fidelity(fidelity::FidelityArgs),
    /// Train a policy on LeRobot v3.0 datasets, on the CPU.
    Train(train::TrainArgs),
    /// Serve a trained policy.
    #[command(subcommand)]
    Policy(policy::PolicyCommand),
    /// The paper's comparison in one command: generate, train and evaluate every method, and tabulate.
    Experiment(experiment::ExperimentArgs),
}

/// The task file a `--task` argument names: a path when it has a folder or
/// ends in `.toml`, else `<assets>/tasks/<name>.toml`.
fn task_path(assets: &Path, task: &str) -> PathBuf {
    let path = Path::new(task);
    if path.extension().is_some_and(|e| e == "toml") || path.components().count() > 1 {
        path.into()
    } else {
        assets.join("tasks").join(format!("{task}.toml"))
    }
}

/// The bundled demonstration of a task: `<assets>/demos/<task>.json`.
fn demo_path(assets: &Path, task: &str) -> PathBuf {
    assets.join("demos").join(format!("{task}.json"))
}

/// Task `task` and its demonstration (`demo`, or the bundled one), with the demonstration's path.
fn load_task_and_demo(
    assets: &Path,
    task: &str,
    demo: Option<&Path>,
) -> Result<(crate::task::spec::Task, crate::episode::demo::Demo, PathBuf), String> {
    let task =
        crate::task::spec::Task::from_file(&task_path(assets, task)).map_err(|e| chain(&e))?;
    let demo_file = demo.map_or_else(|| demo_path(assets, &task.spec.name), Path::to_path_buf);
    let demo = crate::episode::demo::Demo::from_file(&demo_file).map_err(|e| chain(&e))?;
    Ok((task, demo, demo_file))
}

/// An N x 3 state file (`.npy` or `.ply`) as arrays, or the reader's message.
fn read_points(path: &Path) -> Result<Vec<[f32; 3]>, String> {
    crate::sim::particle_file::read_particle_arrays(path).map_err(|e| chain(&e))
}

/// Prints `result` as one JSON line, or as the table row `row` makes.
#[cfg(feature = "bench")]
fn print_result<T: serde::Serialize>(
    json: bool,
    result: &T,
    row: impl FnOnce() -> String,
) -> Result<(), String> {
    if json {
        println!("{}", serde_json::to_string(result).map_err(|e| chain(&e))?);
    } else {
        println!("{}", row());
    }
    Ok(())
}

/// Reads an image size written `WIDTHxHEIGHT`.
fn parse_size(text: &str) -> Result<(usize, usize), String> {
    let parsed = text
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)));
    match parsed {
        Some((w, h)) if w >= 16 && h >= 16 && w % 2 == 0 && h % 2 == 0 => Ok((w, h)),
        _ => Err(format!(
            "size `{text}` is not WIDTHxHEIGHT with even sides of at least 16 (for example 424x240)"
        )),
    }
}

/// All cores.
/// A test hook's hold: says `why` on standard error and waits until
/// standard input closes.
fn hold(why: &str) {
    eprintln!("{why}");
    let _ = std::io::copy(&mut std::io::stdin(), &mut std::io::sink());
}

/// Draws `event` on `bars`; first, when it begins state `hold_before`,
/// holds there (see [`hold`]) with a line naming `command`.
fn render_holding(
    bars: &progress_bars::StageBars,
    event: crate::pipeline::progress::Progress,
    hold_before: Option<u64>,
    command: &str,
) {
    if let crate::pipeline::progress::Progress::Begun { item, .. } = &event
        && hold_before == Some(*item)
    {
        hold(&format!("{command}: holding before state {item}"));
    }
    bars.render(event);
}

fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Runs the command line and returns the process exit code.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let assets = cli.assets.unwrap_or_else(|| PathBuf::from(BUNDLED_ASSETS));
    // A SIMD level the CPU lacks is refused before any command writes a file.
    if let Err(e) = crate::sim::simd::SimdLevel::from_env() {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        #[cfg(feature = "bench")]
        Command::Bench(command) => bench::run(&assets, command),
        Command::Tasks => tasks::run(&assets),
        Command::Replay(args) => replay::run(&assets, &args),
        Command::Demo(args) => demo::run(&assets, &args),
        Command::Perturb(args) => perturb::run_command(&assets, &args),
        Command::Analyze(args) => analyze::run(&args),
        Command::Warp(args) => warp::run(&assets, &args),
        Command::Render(args) => render::run(&assets, &args),
        Command::MakeSplats(args) => make_splats::run(&assets, &args),
        Command::Generate(args) => generate::run(&assets, &args),
        Command::Merge(args) => generate::merge(&assets, &args),
        Command::Eval(args) => eval::run(&assets, &args),
        Command::EvalMerge(args) => eval::merge(&args),
        Command::Serve(args) => serve::run_serve(&assets, &args),
        Command::Plugins { host, command } => serve::run_plugins(&host, &command),
        Command::Job { host, command } => serve::run_job(&host, &command),
        Command::Status(host) => serve::run_status(&host),
        Command::Stop(host) => serve::run_stop(&host),
        Command::Schemas => serve::run_schemas(),
        Command::PluginHost(args) => plugin_host::run(&args),
        Command::Fidelity(args) => fidelity::run_command(&assets, &args),
        Command::Train(args) => train::run(&args),
        Command::Policy(command) => policy::run(&command),
        Command::Experiment(args) => experiment::run(&assets, &args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
