//! `deformgen replay`: a demonstration executed in its task's scene, the
//! criterion's figures and the verdict printed, and with `--out` the
//! particles and executed states of every frame written.

use crate::error::chain;
use clap::Args;
use std::path::{Path, PathBuf};

use super::default_threads;
use crate::episode::replay::{Episode, replay};
use crate::io::atomic::write_json;
use crate::io::npy::write_f32;
use crate::sim::body::Body;
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;

/// Options of `replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long)]
    task: String,
    /// Demonstration file (default: `<assets>/demos/<task>.json`).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Integrator (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    integrator: Option<IntegratorKind>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Folder to write `particles.npy` (T x N x 3), `states.npy` and `commands.npy` (T x 8) and `outcome.json` to.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace files already in `--out`.
    #[arg(long)]
    force: bool,
}

/// The files `--out` receives.
const OUTPUTS: [&str; 4] = [
    "particles.npy",
    "states.npy",
    "commands.npy",
    "outcome.json",
];

/// Runs `replay`.
pub fn run(assets: &Path, args: &ReplayArgs) -> Result<(), String> {
    let (task, demo, demo_file) =
        super::load_task_and_demo(assets, &args.task, args.demo.as_deref())?;
    let state = demo
        .initial_state_for(&demo_file, &task.spec.name, &task.body)
        .map_err(|e| chain(&e))?;
    if let Some(out) = &args.out {
        check_out(out, args.force)?;
    }
    let config = SimulatorConfig::new(
        args.integrator.unwrap_or(task.spec.integrator),
        args.threads.unwrap_or_else(default_threads),
    );
    println!(
        "replaying {} ({} frames) on task {} with {} ({} threads)",
        demo_file.display(),
        demo.commands.len(),
        task.spec.name,
        config.integrator.name(),
        config.threads
    );
    let started = std::time::Instant::now();
    let episode = replay(&task, state, &demo.commands, config).map_err(|e| chain(&e))?;
    println!(
        "simulated {} frames in {:.1} s",
        episode.history.len(),
        started.elapsed().as_secs_f64()
    );
    println!("{}", episode.outcome);
    println!("success: {}", episode.outcome.success());
    if let Some(out) = &args.out {
        write_episode(out, &task.body, &demo.commands, &episode)?;
        println!("wrote {} to {}", OUTPUTS.join(", "), out.display());
    }
    Ok(())
}

/// Creates `out` and checks that it holds none of the outputs unless `force`.
fn check_out(out: &Path, force: bool) -> Result<(), String> {
    std::fs::create_dir_all(out)
        .map_err(|e| format!("cannot create output folder {}: {e}", out.display()))?;
    if force {
        return Ok(());
    }
    match OUTPUTS.iter().map(|f| out.join(f)).find(|p| p.exists()) {
        Some(existing) => Err(format!(
            "{} already exists; choose another --out folder or pass --force to replace it",
            existing.display()
        )),
        None => Ok(()),
    }
}

/// Writes the episode's arrays (particles in the object's own order) and verdict.
fn write_episode(
    out: &Path,
    body: &Body,
    commands: &[[f32; 8]],
    episode: &Episode,
) -> Result<(), String> {
    let frames = episode.history.len() as u64;
    let mut particles = Vec::with_capacity(episode.history.len() * body.len() * 3);
    let mut scratch = body.rest_state();
    for x in &episode.history {
        scratch.x.clone_from(x);
        for p in body.positions_in_original_order(&scratch) {
            particles.extend_from_slice(&p.to_array());
        }
    }
    let flat = |rows: &[[f32; 8]]| rows.iter().flatten().copied().collect::<Vec<f32>>();
    let written = [
        write_f32(
            &out.join(OUTPUTS[0]),
            &[frames, body.len() as u64, 3],
            &particles,
        ),
        write_f32(
            &out.join(OUTPUTS[1]),
            &[frames, 8],
            &flat(&episode.executed),
        ),
        write_f32(&out.join(OUTPUTS[2]), &[frames, 8], &flat(commands)),
        write_json(&out.join(OUTPUTS[3]), &episode.outcome),
    ];
    written
        .into_iter()
        .collect::<Result<Vec<()>, _>>()
        .map(|_| ())
        .map_err(|e| chain(&e))
}
