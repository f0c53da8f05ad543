//! One episode replayed with both cameras: the scene settles under the first
//! command, then every frame is rendered (the observation), encoded, and
//! stepped under its command (the action); the task judges the frames and
//! the episode is staged, success or not.

use std::path::Path;
use std::time::Instant;
use thiserror::Error;

use crate::episode::scene::{Scene, SceneError};
use crate::record::mcap_episode::{FrameRecord, McapEpisode, McapError};
use crate::record::staged::{
    EpisodeFrames, EpisodeMeta, MCAP_FILE, StageError, StageTimes, stage, start_partial,
};
use crate::record::stats::ImageSampler;
use crate::record::video::{VideoEncoder, VideoError};
use crate::render::{RenderState, Renderer, RendererKind, StartError};
use crate::robot::controller::{CommandError, IkRule};
use crate::sim::body::ParticleState;
use crate::sim::simulator::Simulator;
use crate::task::spec::Task;

/// Frames per second of every recording.
pub const FPS: u32 = 30;
/// Frames the scene settles before recording (pipeline.md, stage 3).
pub const SETTLE_FRAMES: usize = 30;

/// Why an episode could not be recorded (the run stops: these are not task failures).
#[derive(Debug, Error)]
pub enum RecordError {
    /// The scene could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// Video could not be encoded.
    #[error(transparent)]
    Video(#[from] VideoError),
    /// The images could not start.
    #[error(transparent)]
    Start(#[from] StartError),
    /// The recording could not be written.
    #[error(transparent)]
    Mcap(#[from] McapError),
    /// The episode could not be staged.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// No commands.
    #[error("state {0}: the trajectory has no frames")]
    Empty(u64),
}

/// How episodes are recorded.
#[derive(Clone, Copy, Debug)]
pub struct RecordSettings {
    /// Also write an MCAP recording.
    pub mcap: bool,
    /// How the arm answers a command its IK does not reach.
    pub ik_rule: IkRule,
}

/// Both cameras of an episode being filmed: rendered, encoded and sampled for statistics.
pub struct Filming<'a> {
    renderer: &'a Renderer,
    state: RenderState,
    encoders: [VideoEncoder; 2],
    samplers: [ImageSampler; 2],
}

impl<'a> Filming<'a> {
    /// Encoders and samplers for `renderer`'s images of an episode whose
    /// renderer state is `state`.
    pub fn new(renderer: &'a Renderer, state: RenderState) -> Result<Self, VideoError> {
        let size = renderer.size();
        Ok(Self {
            renderer,
            state,
            encoders: [VideoEncoder::new(size, FPS)?, VideoEncoder::new(size, FPS)?],
            samplers: [ImageSampler::new(10, 4), ImageSampler::new(10, 4)],
        })
    }

    /// The (front, wrist) samples of `scene` now, with the time rendering and encoding took.
    pub fn shoot(
        &mut self,
        scene: &Scene,
        times: &mut StageTimes,
    ) -> Result<[Vec<u8>; 2], VideoError> {
        let clock = Instant::now();
        let images = self.renderer.render(&mut self.state, scene);
        times.render_s += clock.elapsed().as_secs_f64();
        let clock = Instant::now();
        let (w, h) = self.renderer.size();
        let [front, wrist] = [&images.front, &images.wrist];
        let samples = [
            self.encoders[0].encode(front)?,
            self.encoders[1].encode(wrist)?,
        ];
        self.samplers[0].add(&front.rgb, w, h);
        self.samplers[1].add(&wrist.rgb, w, h);
        times.encode_s += clock.elapsed().as_secs_f64();
        Ok(samples)
    }
}

/// Steps `scene` `frames` frames under `command`; a refusal gives the frame and why.
pub fn settle(
    scene: &mut Scene,
    simulator: &mut Simulator,
    command: &[f32; 8],
    frames: usize,
) -> Result<(), (usize, CommandError)> {
    for frame in 0..frames {
        scene.step(simulator, command).map_err(|e| (frame, e))?;
    }
    Ok(())
}

/// The state (object order) `positions` settle into in `task`'s scene over
/// [`SETTLE_FRAMES`] frames under `command`: where an episode from them starts.
pub fn settled_state(
    task: &Task,
    positions: &[[f32; 3]],
    command: &[f32; 8],
    simulator: &mut Simulator,
) -> Result<Vec<[f32; 3]>, String> {
    let points: Vec<glam::Vec3> = positions.iter().map(|p| glam::Vec3::from(*p)).collect();
    let state = task
        .body
        .state_from_original_order(&points)
        .map_err(|e| e.to_string())?;
    let mut scene = Scene::new(task, state).map_err(|e| e.to_string())?;
    settle(&mut scene, simulator, command, SETTLE_FRAMES)
        .map_err(|(frame, e)| format!("settling frame {frame}: {e}"))?;
    Ok(task.body.arrays_in_original_order(&scene.state))
}

/// One episode to record.
pub struct EpisodeJob<'a> {
    /// The state's index (names the staged episode).
    pub index: u64,
    /// The object's state at the start.
    pub state: ParticleState,
    /// The commands, one per frame.
    pub commands: &'a [[f32; 8]],
}

/// Replays `job`, with both cameras if there is a `renderer`, and stages
/// the episode in `run` (the time the staging itself takes is not in the
/// times it records). A command the robot refuses, or a diverging
/// simulation, ends the episode as a failure with that reason.
pub fn record_episode(
    task: &Task,
    renderer: Option<&Renderer>,
    simulator: &mut Simulator,
    job: EpisodeJob,
    settings: RecordSettings,
    run: &Path,
) -> Result<EpisodeMeta, RecordError> {
    let EpisodeJob {
        index,
        state,
        commands,
    } = job;
    let first = commands.first().ok_or(RecordError::Empty(index))?;
    let partial = start_partial(run, index)?;
    let mut scene = Scene::new(task, state)?;
    scene.robot.set_ik_rule(settings.ik_rule);
    let mut times = StageTimes::default();
    let size = renderer.map_or((0, 0), Renderer::size);
    let mut meta = EpisodeMeta {
        state: index,
        success: false,
        outcome: serde_json::Value::Null,
        length: 0,
        fps: FPS,
        size,
        times,
        image_stats: Default::default(),
        mcap: settings.mcap,
        cameras: renderer.is_some(),
        keypoints: task.keypoints.indices.clone(),
        renderer: renderer.map_or(RendererKind::Flat, Renderer::kind),
    };
    let failed = |meta: &mut EpisodeMeta, reason: String| {
        meta.outcome = serde_json::json!({"kind": "failed", "reason": reason});
        meta.mcap = false;
    };
    let started = Instant::now();
    if let Err((frame, e)) = settle(&mut scene, simulator, first, SETTLE_FRAMES) {
        failed(&mut meta, format!("settling frame {frame}: {e}"));
        stage(run, &meta, None)?;
        return Ok(meta);
    }
    times.physics_s += started.elapsed().as_secs_f64();
    let mut filming = match renderer {
        Some(renderer) => Some(Filming::new(renderer, renderer.start(&scene)?)?),
        None => None,
    };
    let mut mcap = match settings.mcap {
        true => Some(McapEpisode::create(
            &partial.join(MCAP_FILE),
            FPS,
            filming.is_some(),
        )?),
        false => None,
    };
    let mut frames = EpisodeFrames {
        states: Vec::with_capacity(commands.len()),
        actions: Vec::with_capacity(commands.len()),
        environment: Vec::with_capacity(commands.len() * task.keypoints.dim()),
        front: Vec::new(),
        wrist: Vec::new(),
    };
    let mut history = Vec::with_capacity(commands.len());
    let mut refused: Option<(usize, CommandError)> = None;
    for (frame, command) in commands.iter().enumerate() {
        let samples = match filming.as_mut() {
            Some(filming) => Some(filming.shoot(&scene, &mut times)?),
            None => None,
        };
        let observed = scene.robot.state();
        let environment = task.keypoints.positions(&scene.state);
        if let Some(recording) = mcap.as_mut() {
            let clock = Instant::now();
            recording.frame(&FrameRecord {
                particles: &task.body.positions_in_original_order(&scene.state),
                state: &observed,
                action: command,
                environment: &environment,
                cameras: samples.as_ref().map(|[f, w]| [&f[..], &w[..]]),
            })?;
            times.write_s += clock.elapsed().as_secs_f64();
        }
        frames.states.push(observed);
        frames.actions.push(*command);
        frames.environment.extend(environment);
        if let Some([f, w]) = samples {
            frames.front.push(f);
            frames.wrist.push(w);
        }
        let clock = Instant::now();
        let stepped = scene.step(simulator, command).map(|_| ());
        times.physics_s += clock.elapsed().as_secs_f64();
        if let Err(e) = stepped {
            refused = Some((frame, e));
            break;
        }
        if !scene.state.is_finite() {
            failed(
                &mut meta,
                format!("the simulation diverged at frame {frame}"),
            );
            break;
        }
        history.push(scene.state.x.clone());
    }
    let clock = Instant::now();
    if let Some(recording) = mcap {
        recording.finish()?;
    }
    meta.length = frames.states.len();
    if let Some((frame, e)) = refused {
        failed(&mut meta, format!("command of frame {frame} refused: {e}"));
    } else if meta.outcome.is_null() {
        let outcome = task.success.evaluate(&scene.body, &history);
        meta.success = outcome.success();
        meta.outcome = serde_json::to_value(&outcome).unwrap_or_default();
    }
    if meta.success {
        if let Some(Filming {
            samplers: [front, wrist],
            ..
        }) = filming
        {
            meta.image_stats.insert("front".into(), front.finish());
            meta.image_stats.insert("wrist".into(), wrist.finish());
        }
    } else {
        meta.mcap = false;
        let _ = std::fs::remove_file(partial.join(MCAP_FILE));
    }
    times.write_s += clock.elapsed().as_secs_f64();
    meta.times = times;
    stage(run, &meta, meta.success.then_some(&frames))?;
    Ok(meta)
}
