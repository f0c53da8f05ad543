//! `deformgen demo`: a scripted expert's keyframes turned into a
//! demonstration file, replayed once to report whether it succeeds.

use crate::error::chain;
use clap::Args;
use std::path::{Path, PathBuf};

use super::{default_threads, task_path};
use crate::episode::demo::{Demo, Source};
use crate::episode::keyframes::Script;
use crate::episode::replay::replay;
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;

/// Options of `demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The keyframe script (TOML; see `assets/demos/README.md`).
    #[arg(long)]
    keyframes: PathBuf,
    /// Where to write the demonstration (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Write the demonstration even if its replay fails the task.
    #[arg(long)]
    allow_failure: bool,
}

/// Runs `demo`.
pub fn run(assets: &Path, args: &DemoArgs) -> Result<(), String> {
    let script = Script::from_file(&args.keyframes).map_err(|e| chain(&e))?;
    let commands = script
        .commands()
        .map_err(|e| format!("{}: {e}", args.keyframes.display()))?;
    let task = Task::from_file(&task_path(assets, &script.task)).map_err(|e| chain(&e))?;
    let state = task.body.rest_state();
    let config = SimulatorConfig::new(
        task.spec.integrator,
        args.threads.unwrap_or_else(default_threads),
    );
    let episode = replay(&task, state.clone(), &commands, config).map_err(|e| chain(&e))?;
    println!("{} frames; {}", commands.len(), episode.outcome);
    println!("success: {}", episode.outcome.success());
    if !episode.outcome.success() && !args.allow_failure {
        return Err(format!(
            "the script does not succeed on task {}; {} was not written (pass --allow-failure to write it anyway)",
            script.task,
            args.out.display()
        ));
    }
    let task_name = task.spec.name.clone();
    let demo = Demo::new(
        &task_name,
        Source::Scripted(script),
        &task.body,
        &state,
        commands,
    );
    demo.save(&args.out).map_err(|e| chain(&e))?;
    println!("wrote {}", args.out.display());
    Ok(())
}
