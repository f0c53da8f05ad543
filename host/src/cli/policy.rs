//! `deformgen policy serve`: a trained checkpoint on the iceoryx2 policy service.

use clap::{Args, Subcommand};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use crate::error::chain;
use crate::ipc::policy_server::serve_policy;
use crate::train::policy::TrainedPolicy;

/// `policy` subcommands.
#[derive(Debug, Subcommand)]
pub enum PolicyCommand {
    /// Serve a `deformgen train` checkpoint on an iceoryx2 policy service (for `eval --policy iox2:NAME`).
    Serve(ServeArgs),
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
    /// Frames between new chunks: observations in between get the rest of the current chunk.
    #[arg(long, default_value_t = 10)]
    replan: usize,
}

/// Runs a `policy` subcommand until the process is stopped.
pub fn run(command: &PolicyCommand) -> Result<(), String> {
    let PolicyCommand::Serve(args) = command;
    let mut policy = TrainedPolicy::load(&args.checkpoint, args.replan).map_err(|e| chain(&e))?;
    let shape = policy.config().shape;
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
            args.replan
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
