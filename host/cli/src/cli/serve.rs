//! `deformgen serve` and its clients: `plugins`, `job`, `status`, `stop`,
//! all over the running host's control service; and `schemas`, the
//! payload layouts a peer must mirror.

use crate::error::chain;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use deformgen_ipc_schemas::services::control::{ControlReply, ControlRequest, Job, JobState};

use super::{load_task_and_demo, task_path};
use crate::ipc::control::send;
use crate::plugin::{DEFAULT_RUN, default_dir};
use crate::serve::jobs::JobContext;
use crate::serve::jobs_root::JobsRoot;
use crate::serve::{ServeConfig, serve};
use crate::sim::integrator::IntegratorKind;

/// Options of `serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long, default_value = "rope")]
    task: String,
    /// The run name in the service names (`deformgen/RUN/control`, `deformgen/RUN/particles`).
    #[arg(long, default_value = DEFAULT_RUN)]
    run: String,
    /// Plugins to load at start (names or library paths), repeatable.
    #[arg(long = "load")]
    load: Vec<String>,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// Source demonstration (default: `<assets>/demos/<task>.json`).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Integrator (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    integrator: Option<IntegratorKind>,
    /// The folder jobs may write under (default: the current folder); a job whose output lies outside it is refused.
    #[arg(long)]
    jobs_root: Option<PathBuf>,
}

/// Which host to talk to.
#[derive(Debug, Args)]
pub struct HostArgs {
    /// The run name the host serves.
    #[arg(long, default_value = DEFAULT_RUN, global = true)]
    run: String,
    /// Seconds to wait for the host's reply.
    #[arg(long, default_value_t = 30.0, global = true)]
    timeout: f64,
}

/// `plugins`: the running host's plugins.
#[derive(Debug, Subcommand)]
pub enum PluginsCommand {
    /// List the loaded plugins.
    List,
    /// Load a plugin library (a path or a bundled plugin's name).
    Load {
        /// The library.
        library: String,
        /// Register it under this name (default: the plugin's own).
        #[arg(long = "as")]
        name: Option<String>,
    },
    /// Replace the plugin registered as NAME with LIBRARY; the next job uses it.
    Swap {
        /// The registered name.
        name: String,
        /// The new library.
        library: String,
    },
}

/// `job`: start a job on the running host.
#[derive(Debug, Subcommand)]
pub enum JobCommand {
    /// Perturb the task's demo state with a registered strategy plugin.
    Perturb {
        /// The registered plugin.
        #[arg(long)]
        plugin: String,
        /// States 0..N-1.
        #[arg(long)]
        states: u64,
        /// Output folder (on the host's machine).
        #[arg(long)]
        out: PathBuf,
        /// Seed of state 0 (default: the task's).
        #[arg(long)]
        seed: Option<u64>,
        /// Parallel workers on the host.
        #[arg(long, default_value_t = 1)]
        workers: usize,
        /// Wait until the job ends and print its summary.
        #[arg(long)]
        wait: bool,
    },
    /// Replay the task's demo, publishing every frame on the particle stream.
    Replay {
        /// Frames to replay (default: all).
        #[arg(long)]
        frames: Option<usize>,
        /// Wait until the job ends and print its summary.
        #[arg(long)]
        wait: bool,
    },
}

/// Runs `serve` until a `stop`.
pub fn run_serve(assets: &Path, args: &ServeArgs) -> Result<(), String> {
    let (task, _, demo_file) = load_task_and_demo(assets, &args.task, args.demo.as_deref())?;
    let config = ServeConfig {
        task: task.spec.name.clone(),
        run: args.run.clone(),
        context: JobContext {
            task_file: task_path(assets, &args.task),
            demo_file,
            integrator: args.integrator,
        },
        particles: task.body.len(),
        plugins_dir: args.plugins.clone().unwrap_or_else(default_dir),
        preload: args.load.clone(),
        jobs_root: JobsRoot::new(args.jobs_root.as_deref().unwrap_or(Path::new(".")))
            .map_err(|e| chain(&e))?,
    };
    let root = config.jobs_root.path().display().to_string();
    serve(config, |control| {
        println!(
            "serving task {} as run '{}': control {control}, particles deformgen/{}/particles, jobs under {root}",
            task.spec.name, args.run, args.run
        );
    })
    .map_err(|e| chain(&e))?;
    println!("stopped");
    Ok(())
}

fn ask(host: &HostArgs, request: &ControlRequest) -> Result<ControlReply, String> {
    let reply = send(
        &host.run,
        request,
        Duration::from_secs_f64(host.timeout.max(0.0)),
    )
    .map_err(|e| chain(&e))?;
    match reply {
        ControlReply::Error { message } => Err(message),
        other => Ok(other),
    }
}

fn print_json(value: &impl serde::Serialize) {
    println!(
        "{}",
        serde_json::to_string_pretty(value).unwrap_or_else(|e| e.to_string())
    );
}

/// Runs `plugins`.
pub fn run_plugins(host: &HostArgs, command: &PluginsCommand) -> Result<(), String> {
    let request = match command {
        PluginsCommand::List => ControlRequest::ListPlugins,
        PluginsCommand::Load { library, name } => ControlRequest::Load {
            library: absolute(library),
            name: name.clone(),
        },
        PluginsCommand::Swap { name, library } => ControlRequest::Swap {
            name: name.clone(),
            library: absolute(library),
        },
    };
    match ask(host, &request)? {
        ControlReply::Plugins { plugins } => {
            for p in plugins {
                println!(
                    "{}\t{}\t{} {}\t{}",
                    p.name, p.kind, p.plugin, p.version, p.library
                );
            }
        }
        ControlReply::Loaded { plugin, replaced } => match replaced {
            Some(old) => println!("{}: {} replaced by {}", plugin.name, old, plugin.version),
            None => println!(
                "{}: loaded {} {}",
                plugin.name, plugin.plugin, plugin.version
            ),
        },
        other => print_json(&other),
    }
    Ok(())
}

/// A library argument as the host will read it: paths made absolute,
/// bundled names kept.
fn absolute(library: &str) -> String {
    let path = Path::new(library);
    match path.components().count() > 1 || library.ends_with(std::env::consts::DLL_SUFFIX) {
        true => std::path::absolute(path)
            .map_or_else(|_| library.to_string(), |p| p.display().to_string()),
        false => library.into(),
    }
}

/// Runs `job`.
pub fn run_job(host: &HostArgs, command: &JobCommand) -> Result<(), String> {
    let (job, wait) = match command {
        JobCommand::Perturb {
            plugin,
            states,
            out,
            seed,
            workers,
            wait,
        } => (
            Job::Perturb {
                plugin: plugin.clone(),
                states: *states,
                out: std::path::absolute(out)
                    .unwrap_or_else(|_| out.clone())
                    .display()
                    .to_string(),
                seed: *seed,
                workers: *workers,
            },
            *wait,
        ),
        JobCommand::Replay { frames, wait } => (Job::Replay { frames: *frames }, *wait),
    };
    let ControlReply::Started { id } = ask(host, &ControlRequest::Run(job))? else {
        return Err("the host did not start the job".into());
    };
    println!("job {id} started");
    if !wait {
        return Ok(());
    }
    let started = Instant::now();
    loop {
        let ControlReply::Status { jobs, .. } = ask(host, &ControlRequest::Status)? else {
            return Err("the host did not report its status".into());
        };
        match jobs.into_iter().find(|j| j.id == id).map(|j| j.state) {
            Some(JobState::Done { summary }) => {
                print_json(&summary);
                return Ok(());
            }
            Some(JobState::Failed { error }) => return Err(format!("job {id} failed: {error}")),
            Some(JobState::Running) => {}
            None => return Err(format!("the host does not know job {id}")),
        }
        if started.elapsed().as_secs_f64() > 24.0 * 3600.0 {
            return Err(format!("job {id} still runs after a day"));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

/// Runs `status`.
pub fn run_status(host: &HostArgs) -> Result<(), String> {
    print_json(&ask(host, &ControlRequest::Status)?);
    Ok(())
}

/// Runs `stop`.
pub fn run_stop(host: &HostArgs) -> Result<(), String> {
    ask(host, &ControlRequest::Shutdown)?;
    println!(
        "the host of run '{}' stops once its queued jobs are done",
        host.run
    );
    Ok(())
}

/// Runs `schemas`: every payload header's layout as JSON.
pub fn run_schemas() -> Result<(), String> {
    print_json(&deformgen_ipc_schemas::services::layout::all());
    Ok(())
}
