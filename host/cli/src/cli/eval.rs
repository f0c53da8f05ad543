//! `deformgen eval`: closed-loop evaluation of a policy server on held-out states.

use crate::experiment::commands::flag;
use clap::Args;

use crate::eval::Protocol;
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::progress_json::print_json_line;
use super::{default_threads, load_task_and_demo, parse_size};
use crate::error::chain;
use crate::eval::images::ObservationImages;
use crate::eval::merge::merge_evaluations;
use crate::eval::results::Summary;
use crate::eval::states::load_states;
use crate::eval::{EvalConfig, PolicyAddress, evaluate};
use crate::names::Named;
use crate::pipeline::perturb_run::Shard;
use crate::pipeline::progress::Progress;
use crate::render::{Cameras, RendererKind};
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;

/// Options of `eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long = flag::TASK)]
    task: String,
    /// Start states: a `perturb` folder, a dataset split (its `states/`), or `source` for the demo's own.
    #[arg(long = flag::STATES)]
    states: String,
    /// The policy: `iox2:SERVICE` (shared memory) or `ws://HOST:PORT` (OpenPI websocket).
    #[arg(long = flag::POLICY)]
    policy: String,
    /// Episodes to run; episode e starts from state e modulo the number of
    /// states (default: one per state).
    #[arg(long)]
    episodes: Option<u64>,
    /// `released` (the released code's: 900 policy frames after the 30
    /// settling ones, one rollout per state, the released rules deciding) or
    /// `default` (480 frames, the task file's rules).
    #[arg(long = flag::PROTOCOL, value_parser = super::named_choice::named::<Protocol>(), default_value = "released")]
    protocol: Protocol,
    /// Folder for `episodes.jsonl`, `summary.json` and the recordings.
    #[arg(long = flag::OUT)]
    out: PathBuf,
    /// Actions executed from each chunk before the next observation.
    #[arg(long = flag::REPLAN, default_value_t = 10)]
    replan: usize,
    /// Milliseconds to wait for each answer.
    #[arg(long, default_value_t = 5000)]
    timeout_ms: u64,
    /// Policy frames per episode before it is judged (default: the protocol's).
    #[arg(long)]
    max_frames: Option<usize>,
    /// Parallel episodes, each with its own connection (default: all cores).
    #[arg(long = flag::WORKERS)]
    workers: Option<usize>,
    /// Stop the run at the first episode the policy fails.
    #[arg(long)]
    fail_fast: bool,
    /// Record every rollout as MCAP in `OUT/rollouts/`.
    #[arg(long)]
    mcap: bool,
    /// Image size WIDTHxHEIGHT (default: the cameras').
    #[arg(long = flag::SIZE, value_parser = parse_size)]
    size: Option<(usize, usize)>,
    /// `both` (front and wrist images in every observation) or `none` (the
    /// state and the keypoints only).
    #[arg(long = flag::CAMERAS, value_parser = super::named_choice::named::<Cameras>(), default_value = "both")]
    cameras: Cameras,
    /// How the images are drawn: `splat` (the task's 3D Gaussian splats,
    /// the default where the task has splat assets) or `flat` (flat-shaded
    /// boxes and balls, the default otherwise).
    #[arg(long = flag::RENDERER, value_parser = super::named_choice::named::<RendererKind>())]
    renderer: Option<RendererKind>,
    /// `rendered` (the frames as drawn) or `video` (each camera's frames
    /// through the H.264 encoder and decoder of `generate`'s videos and
    /// `train`'s reader, as a policy trained on them saw them).
    #[arg(long = flag::IMAGES, value_parser = super::named_choice::named::<ObservationImages>(), default_value = "rendered")]
    images: ObservationImages,
    /// Source demonstration, for `--states source` (default: the bundled one).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Integrator (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    integrator: Option<IntegratorKind>,
    /// Only episodes e with e mod n = i; join the shards with `deformgen eval-merge`.
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Print the progress as JSON lines (for launchers) instead of a sentence per episode.
    #[arg(long)]
    progress_json: bool,
}

/// Options of `eval-merge`.
#[derive(Debug, Args)]
pub struct EvalMergeArgs {
    /// Folder the joined `episodes.jsonl` and `summary.json` are written to.
    #[arg(long)]
    out: PathBuf,
    /// The shards' results folders (all of one evaluation, each with a different --shard).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
}

/// Refuses `--images video` with `--cameras none`, which renders nothing to pass through the codec.
pub(super) fn check_images(cameras: Cameras, images: ObservationImages) -> Result<(), String> {
    if cameras == Cameras::None && images == ObservationImages::Video {
        return Err("--images video passes the cameras' frames through the datasets' codec, but --cameras none renders no images: drop one of them".into());
    }
    Ok(())
}

/// Runs `eval`.
pub fn run(assets: &std::path::Path, args: &EvalArgs) -> Result<(), String> {
    let policy: PolicyAddress = args.policy.parse()?;
    let (mut task, _, demo_file) = load_task_and_demo(assets, &args.task, args.demo.as_deref())?;
    if args.protocol == Protocol::Released {
        task.success.decide_by_released_rules(true);
    }
    let states = load_states(&task, &args.states, &demo_file).map_err(|e| chain(&e))?;
    let episodes = args.episodes.unwrap_or(states.len() as u64);
    check_images(args.cameras, args.images)?;
    let kind = RendererKind::for_task(args.renderer, &task);
    let renderer = args.cameras.renderer(&task, args.size, kind)?;
    let config = EvalConfig {
        policy,
        episodes,
        shard: args.shard,
        out: args.out.clone(),
        replan: args.replan,
        max_frames: args.max_frames.unwrap_or(args.protocol.policy_frames()),
        protocol: args.protocol,
        record: args.mcap,
        timeout: Duration::from_millis(args.timeout_ms),
        workers: args.workers.unwrap_or_else(default_threads),
        fail_fast: args.fail_fast,
        simulator: SimulatorConfig::new(args.integrator.unwrap_or(task.spec.integrator), 1),
        images: args.images,
    };
    let images = match &renderer {
        Some(r) => format!(
            "{}x{} {} images ({} renderer)",
            r.size().0,
            r.size().1,
            args.images.name(),
            r.kind().name()
        ),
        None => "no images".into(),
    };
    println!(
        "evaluating {} on task {}: {} episodes over {} states, {images} and {} keypoints, replan {}, {} workers",
        config.policy,
        task.spec.name,
        config.episodes,
        states.len(),
        task.keypoints.len(),
        config.replan,
        config.workers
    );
    if args.progress_json {
        print_json_line(&Progress::Started {
            stage: "eval".into(),
            unit: "episodes",
            total: config.episode_numbers().count() as u64,
        });
    }
    let summary = evaluate(&task, renderer.as_ref(), &states, &config, |r| {
        if args.progress_json {
            print_json_line(&Progress::Judged { success: r.success });
            return;
        }
        let verdict = match (r.success, &r.reason) {
            (true, _) => "success".to_string(),
            (false, Some(reason)) => format!("failed: {reason}"),
            (false, None) => "failed".to_string(),
        };
        println!(
            "episode {} (state {}): {verdict}, {} frames, {} requests",
            r.episode, r.state, r.frames, r.requests
        );
    })
    .map_err(|e| chain(&e))?;
    print_summary(&summary, &args.out);
    if let Some(reason) = &summary.stopped {
        return Err(format!("the run stopped early: {reason}"));
    }
    Ok(())
}

/// Says how a run (or a merged one) in `out` went.
fn print_summary(summary: &Summary, out: &Path) {
    println!(
        "{} of {} episodes succeeded: {:.1} % (95% Wilson interval {:.1}-{:.1} %), {:.1} frames/s; results in {}",
        summary.successes,
        summary.episodes,
        100.0 * summary.success_rate,
        100.0 * summary.wilson_95[0],
        100.0 * summary.wilson_95[1],
        summary.frames_per_second,
        out.display()
    );
}

/// Runs `eval-merge`.
pub fn merge(args: &EvalMergeArgs) -> Result<(), String> {
    let summary = merge_evaluations(&args.shards, &args.out).map_err(|e| chain(&e))?;
    print_summary(&summary, &args.out);
    Ok(())
}
