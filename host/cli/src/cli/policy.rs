//! `deformgen policy serve`: a trained checkpoint on the iceoryx2 policy
//! service; `deformgen policy loss`: its open-loop error on any datasets.

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use super::default_threads;
use crate::error::chain;
use crate::ipc::policy_server::serve_policy;
use crate::train::open_loop::open_loop_score;
use crate::train::policy::TrainedPolicy;
use crate::train::process::prepare_for_tensors;

/// `policy` subcommands.
#[derive(Debug, Subcommand)]
pub enum PolicyCommand {
    /// Serve a `deformgen train` checkpoint on an iceoryx2 policy service (for `eval --policy iox2:NAME`).
    Serve(ServeArgs),
    /// A checkpoint's open-loop error on the demonstrations of LeRobot v3.0 datasets (a test split's: states it never trained on).
    Loss(LossArgs),
}

/// Options of `policy loss`.
#[derive(Debug, Args)]
pub struct LossArgs {
    /// The checkpoint folder `train` wrote.
    #[arg(long)]
    checkpoint: PathBuf,
    /// A LeRobot v3.0 dataset; repeat to measure on several together.
    #[arg(long = "dataset", required = true)]
    datasets: Vec<PathBuf>,
    /// Threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the figures as one JSON object.
    #[arg(long)]
    json: bool,
}

/// Options of `policy serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// The checkpoint folder `train` wrote.
    #[arg(long)]
    checkpoint: PathBuf,
    /// The iceoryx2 service, e.g. `deformgen/default/policy`.
    #[arg(long)]
    service: String,
    /// Frames between new chunks: observations in between get the rest of
    /// the current chunk (default: the checkpoint's whole chunk; shorter
    /// lets a memoryless policy wait where its demonstrations paused).
    #[arg(long)]
    replan: Option<usize>,
}

/// Runs a `policy` subcommand (`serve` until the process is stopped).
pub fn run(command: &PolicyCommand) -> Result<(), String> {
    match command {
        PolicyCommand::Serve(args) => serve(args),
        PolicyCommand::Loss(args) => loss(args),
    }
}

/// Runs `policy loss`.
fn loss(args: &LossArgs) -> Result<(), String> {
    let threads = args.threads.unwrap_or_else(default_threads);
    prepare_for_tensors(threads);
    let score =
        open_loop_score(&args.checkpoint, &args.datasets, threads).map_err(|e| chain(&e))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&score).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    let c = &score.by_component;
    let position_mm = (c[0] + c[1] + c[2]) / 3.0 * 1000.0;
    let quaternion = (c[3] + c[4] + c[5] + c[6]) / 4.0;
    println!(
        "{}: open-loop L1 {:.4} (normalised, the training loss's units) over {} episodes, {} frames; mean absolute error of a chunk's action: position {position_mm:.2} mm, quaternion component {quaternion:.4}, gripper {:.4}",
        args.checkpoint.display(),
        score.normalised,
        score.episodes,
        score.frames,
        c[7]
    );
    Ok(())
}

/// Runs `policy serve` until the process is stopped.
fn serve(args: &ServeArgs) -> Result<(), String> {
    // One observation at a time: no tensor is large enough to share out,
    // and the server should not spin beside the evaluation's workers.
    prepare_for_tensors(1);
    let mut policy = TrainedPolicy::load(&args.checkpoint, args.replan).map_err(|e| chain(&e))?;
    let shape = policy.config().shape;
    let replan = policy.replan();
    let kind = policy.config().policy.clone();
    let sees = match policy.config().image {
        Some(size) => format!("both cameras at {size}"),
        None => format!("{} keypoints", shape.environment_dim / 3),
    };
    let never = AtomicBool::new(false);
    let ready = || {
        println!(
            "serving the {kind} policy of {} on iox2:{} ({sees}, chunk {}, replan {})",
            args.checkpoint.display(),
            args.service,
            shape.chunk,
            replan
        )
    };
    serve_policy(
        &args.service,
        shape.chunk,
        &never,
        ready,
        |header, payload| policy.answer(header, payload),
    )
    .map(|_| ())
    .map_err(|e| chain(&e))
}
