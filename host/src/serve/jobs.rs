//! The jobs a running host runs, one at a time on its job thread, with the
//! plugins registered when each job starts.

use std::path::PathBuf;
use std::sync::Arc;

use deformgen_ipc_schemas::services::control::Job;
use deformgen_ipc_schemas::services::particles::ParticleFrameHeader;

use crate::episode::demo::Demo;
use crate::episode::replay::replay_watched;
use crate::error::chain;
use crate::ipc::particle_stream::ParticleStream;
use crate::pipeline::perturb::Source;
use crate::pipeline::perturb_run::{RunConfig, Shard, run};
use crate::pipeline::progress::ignore;
use crate::pipeline::record_episode::FPS;
use crate::plugin::hot_swap::HotPlugin;
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;

/// What every job of one host shares.
pub struct JobContext {
    /// The task file.
    pub task_file: PathBuf,
    /// The demonstration file.
    pub demo_file: PathBuf,
    /// The integrator, the task's when `None`.
    pub integrator: Option<IntegratorKind>,
}

/// Runs job `id`: `plugin` is the registered plugin a perturb job names.
/// Gives the job's summary.
pub fn run_job(
    context: &JobContext,
    id: u64,
    job: &Job,
    plugin: Option<Arc<HotPlugin>>,
    stream: &ParticleStream,
) -> Result<serde_json::Value, String> {
    match job {
        Job::Perturb {
            plugin: name,
            states,
            out,
            seed,
            workers,
        } => {
            let plugin = plugin.ok_or_else(|| format!("no plugin is loaded as '{name}'"))?;
            let (current, _) = plugin.for_next_job();
            let task = Task::from_file(&context.task_file).map_err(|e| chain(&e))?;
            let (source, simulator) = Source::load(
                task,
                &context.demo_file,
                context.integrator,
                current.name(),
                toml::Table::new(),
            )
            .map_err(|e| chain(&e))?;
            let config = RunConfig {
                strategy: name.clone(),
                count: *states,
                out: PathBuf::from(out),
                seed_base: *seed,
                shard: Shard::ALL,
                workers: (*workers).max(1),
                simulator,
                reuse: None,
            };
            // What the run notes (swaps, failed states) is in its summary.
            let summary = run(&source, &plugin, &config, &ignore).map_err(|e| chain(&e))?;
            Ok(serde_json::json!({
                "plugin": current.name(),
                "version": current.version(),
                "written": summary.written,
                "skipped": summary.skipped,
                "failed": summary.failed,
                "out": out,
            }))
        }
        Job::Replay { frames } => replay_demo(context, id, *frames, stream),
    }
}

/// Replays the task's demo, publishing every frame.
fn replay_demo(
    context: &JobContext,
    id: u64,
    frames: Option<usize>,
    stream: &ParticleStream,
) -> Result<serde_json::Value, String> {
    let task = Task::from_file(&context.task_file).map_err(|e| chain(&e))?;
    let demo = Demo::from_file(&context.demo_file).map_err(|e| chain(&e))?;
    let state = demo
        .initial_state_for(&context.demo_file, &task.spec.name, &task.body)
        .map_err(|e| chain(&e))?;
    let count = frames
        .unwrap_or(demo.commands.len())
        .min(demo.commands.len());
    let config = SimulatorConfig::new(context.integrator.unwrap_or(task.spec.integrator), 1);
    let mut published = 0u64;
    let mut publish_error = None;
    let episode = replay_watched(
        &task,
        state,
        &demo.commands[..count],
        config,
        |frame, scene| {
            let header = ParticleFrameHeader {
                job: id,
                frame: frame as u64,
                sim_time: (frame + 1) as f64 / FPS as f64,
                particle_count: 0,
            };
            match stream.publish(header, &scene.body, &scene.state) {
                Ok(()) => published += 1,
                Err(e) => {
                    publish_error.get_or_insert(chain(&e));
                }
            }
        },
    )
    .map_err(|e| chain(&e))?;
    if let Some(e) = publish_error {
        return Err(e);
    }
    Ok(serde_json::json!({
        "frames": count,
        "published": published,
        "success": episode.outcome.success(),
    }))
}
