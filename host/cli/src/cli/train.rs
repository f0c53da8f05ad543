//! `deformgen train`: a policy from LeRobot v3.0 datasets, on the CPU.

use crate::error::chain;
use crate::experiment::commands::flag;
use clap::Args;
use std::path::PathBuf;

use super::default_threads;
use super::progress_bars::stage_bar;
use crate::train::adamw::AdamWSettings;
use crate::train::images::ImageSize;
use crate::train::process::prepare_for_tensors;
use crate::train::{PolicyKind, TrainSettings, train};

/// Options of `train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A LeRobot v3.0 dataset (a `generate` split's `lerobot-v3`); repeat to train on several.
    #[arg(long = flag::DATASET, required = true)]
    datasets: Vec<PathBuf>,
    /// The policy: `keypoints` (the state and the object keypoints to an
    /// action chunk) or `image` (both cameras and the state to one).
    #[arg(long = flag::POLICY, value_parser = super::named_choice::named::<PolicyKind>())]
    policy: PolicyKind,
    /// The image policy: the size both cameras are shrunk to (default 96x56).
    #[arg(long)]
    image_size: Option<ImageSize>,
    /// Optimiser steps.
    #[arg(long = flag::STEPS)]
    steps: usize,
    /// Samples per step.
    #[arg(long = flag::BATCH, default_value_t = 64)]
    batch: usize,
    /// Seed of the weights, the validation split and the batches.
    #[arg(long = flag::SEED, default_value_t = 0)]
    seed: u64,
    /// Threads (default: all cores); the same seed and threads give the same weights.
    #[arg(long = flag::THREADS)]
    threads: Option<usize>,
    /// Frames of observation history.
    #[arg(long, default_value_t = 2)]
    history: usize,
    /// Actions per predicted chunk.
    #[arg(long, default_value_t = 50)]
    chunk: usize,
    /// Hidden layers' widths, comma-separated.
    #[arg(long, default_value = "256,256", value_delimiter = ',')]
    hidden: Vec<usize>,
    /// AdamW learning rate.
    #[arg(long, default_value_t = 1e-3)]
    lr: f64,
    /// Steps between checkpoints (a killed run resumes from the last).
    #[arg(long, default_value_t = 100)]
    checkpoint_every: usize,
    /// Train on the first K episodes of the datasets only, in order (for data-scale runs).
    #[arg(long = flag::EPISODES)]
    episodes: Option<usize>,
    /// Leave out the first K episodes of the datasets (with `--episodes`, a
    /// window of them: `--skip-episodes 100 --episodes 100` trains on 100-199).
    #[arg(long)]
    skip_episodes: Option<usize>,
    /// Stop after this step's checkpoint, as if killed there (the next run resumes).
    #[arg(long)]
    stop_after: Option<usize>,
    /// The checkpoint folder: model.safetensors, config.json, train.json, loss.png.
    #[arg(long = flag::OUT)]
    out: PathBuf,
    /// Hide the progress bar.
    #[arg(long = flag::QUIET)]
    quiet: bool,
}

/// Runs `train`.
pub fn run(args: &TrainArgs) -> Result<(), String> {
    let threads = args.threads.unwrap_or_else(default_threads);
    prepare_for_tensors(threads);
    let settings = TrainSettings {
        policy: args.policy,
        datasets: args
            .datasets
            .iter()
            .map(|d| std::path::absolute(d).unwrap_or_else(|_| d.clone()))
            .collect(),
        steps: args.steps,
        batch: args.batch,
        seed: args.seed,
        threads,
        history: args.history,
        chunk: args.chunk,
        hidden: args.hidden.clone(),
        optimiser: AdamWSettings {
            lr: args.lr,
            ..AdamWSettings::default()
        },
        checkpoint_every: args.checkpoint_every,
        episodes: args.episodes,
        skip_episodes: args.skip_episodes,
        image_size: args.image_size,
    };
    let bar = stage_bar("train", "steps", args.steps as u64, !args.quiet);
    let summary = train(&settings, &args.out, args.stop_after, |done| {
        bar.set_position(done as u64)
    })
    .map_err(|e| chain(&e))?;
    bar.finish_and_clear();
    let validation = summary
        .validation
        .map_or("no held-out episodes".into(), |v| {
            format!("validation {v:.4}")
        });
    println!(
        "{} policy: {} of {} steps, loss {:.4} (first 10) to {:.4} (last 10), {validation}, {:.1} steps/s; checkpoint in {}",
        settings.policy.name(),
        summary.steps_done,
        settings.steps,
        summary.first_and_last[0],
        summary.first_and_last[1],
        summary.steps_per_second,
        args.out.display()
    );
    Ok(())
}
