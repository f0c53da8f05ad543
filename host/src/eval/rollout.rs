//! One closed-loop episode: the scene settles holding the robot's start
//! pose, then, until the frame limit or the policy's end, the observation
//! goes out, a checked action chunk comes back, and its first K actions are
//! executed at 30 Hz. The task's criterion judges the frames.

use std::path::PathBuf;
use std::time::Instant;

use deformgen_ipc_schemas::services::policy::PolicyRequestHeader;

use super::images::{EpisodeImages, ObservationImages};
use super::results::EpisodeResult;
use crate::episode::scene::Scene;
use crate::pipeline::record_episode::{FPS, Filming, SETTLE_FRAMES, settle};
use crate::policy::{PolicyAnswer, PolicyClient, PolicyError};
use crate::record::mcap_episode::{FrameRecord, McapEpisode};
use crate::record::staged::StageTimes;
use crate::render::Renderer;
use crate::robot::controller::IkRule;
use crate::sim::body::ParticleState;
use crate::sim::simulator::Simulator;
use crate::task::spec::Task;

/// How each episode runs.
#[derive(Clone, Debug)]
pub struct RolloutSettings {
    /// Actions executed per observation (the rest of a chunk is dropped).
    pub replan: usize,
    /// Frames after which the episode is judged.
    pub max_frames: usize,
    /// Record the rollout as MCAP here.
    pub mcap: Option<PathBuf>,
    /// How the arm answers poses out of the IK's reach.
    pub ik_rule: IkRule,
    /// The images the policy is shown.
    pub images: ObservationImages,
}

/// One episode to run.
pub struct RolloutJob {
    /// The episode.
    pub episode: u64,
    /// The start state's index.
    pub state_index: u64,
    /// The start state.
    pub state: ParticleState,
}

/// An episode's result, and the policy error that cut it short, if one did.
pub struct Rollout {
    /// What is recorded.
    pub result: EpisodeResult,
    /// The policy's fault.
    pub policy_error: Option<PolicyError>,
}

/// What an episode runs with.
pub struct RolloutParts<'a> {
    /// The task.
    pub task: &'a Task,
    /// Its renderer (none: observations without images).
    pub renderer: Option<&'a Renderer>,
    /// The worker's simulator.
    pub simulator: &'a mut Simulator,
    /// The worker's policy connection.
    pub policy: &'a mut dyn PolicyClient,
}

/// Runs `job` with `parts`.
pub fn rollout(mut parts: RolloutParts, job: RolloutJob, settings: &RolloutSettings) -> Rollout {
    let started = Instant::now();
    let mut result = EpisodeResult::start(job.episode, job.state_index);
    let mut policy_error = None;
    match run_frames(&mut parts, job, settings, &mut result) {
        Ok(()) => {}
        Err(Stop::Policy(e)) => {
            result.reason = Some(e.to_string());
            result.policy_fault = true;
            policy_error = Some(e);
        }
        Err(Stop::Other(reason)) => result.reason = Some(reason),
    }
    result.wall_s = started.elapsed().as_secs_f64();
    Rollout {
        result,
        policy_error,
    }
}

/// Why an episode ended early.
enum Stop {
    Policy(PolicyError),
    Other(String),
}

/// The episode's loop; on success `result` holds the verdict.
fn run_frames(
    parts: &mut RolloutParts,
    job: RolloutJob,
    settings: &RolloutSettings,
    result: &mut EpisodeResult,
) -> Result<(), Stop> {
    let (task, renderer) = (parts.task, parts.renderer);
    let simulator = &mut *parts.simulator;
    let policy = &mut *parts.policy;
    let mut scene = Scene::new(task, job.state).map_err(|e| Stop::Other(e.to_string()))?;
    scene.robot.set_ik_rule(settings.ik_rule);
    let hold = scene.robot.state();
    settle(&mut scene, simulator, &hold, SETTLE_FRAMES)
        .map_err(|(frame, e)| Stop::Other(format!("settling frame {frame}: {e}")))?;
    let mut recorder = match &settings.mcap {
        Some(path) => Some(Recorder::new(path, renderer, &scene)?),
        None => None,
    };
    let size = renderer.map_or((0, 0), Renderer::size);
    // The policy's view, carried every frame as the recording's is.
    let mut view = match renderer {
        Some(renderer) => Some(
            renderer
                .start(&scene)
                .map_err(|e| Stop::Other(e.to_string()))?,
        ),
        None => None,
    };
    let mut codec = match (renderer, settings.images) {
        (Some(_), ObservationImages::Video) => Some(
            EpisodeImages::new(size)
                .map_err(|e| Stop::Other(format!("the policy's image streams: {e}")))?,
        ),
        _ => None,
    };
    let mut history = Vec::with_capacity(settings.max_frames);
    let mut frame = 0usize;
    'episode: while frame < settings.max_frames {
        let header = PolicyRequestHeader::new(
            job.episode,
            frame as u64,
            frame as f64 / FPS as f64,
            scene.robot.state(),
            size,
            &task.spec.description,
        )
        .with_keypoints(task.keypoints.len());
        let environment = task.keypoints.positions(&scene.state);
        let asked = Instant::now();
        let mut image_error = None;
        let answer = policy.act(&header, &environment, &mut |front, wrist| {
            if let (Some(renderer), Some(view)) = (renderer, view.as_mut()) {
                renderer.render_into(view, &scene, front, wrist);
            }
            if let Some(codec) = codec.as_mut() {
                image_error = codec.show(front, wrist).err();
            }
        });
        if let Some(e) = image_error {
            return Err(Stop::Other(format!("the images of frame {frame}: {e}")));
        }
        // The round trip once drawn; a failed call's whole wait.
        let waited = match answer {
            Ok(_) => policy.last_round_trip(),
            Err(_) => asked.elapsed(),
        };
        result.policy_s += waited.as_secs_f64();
        result.requests += 1;
        let chunk = match answer.map_err(Stop::Policy)? {
            PolicyAnswer::Done => break,
            PolicyAnswer::Actions(chunk) => chunk,
        };
        for action in chunk.iter().take(settings.replan.max(1)) {
            if let Some(recorder) = recorder.as_mut() {
                recorder.frame(task, &scene, action)?;
            }
            scene
                .step(simulator, action)
                .map_err(|e| Stop::Other(format!("action of frame {frame} refused: {e}")))?;
            if !scene.state.is_finite() {
                return Err(Stop::Other(format!(
                    "the simulation diverged at frame {frame}"
                )));
            }
            if let (Some(renderer), Some(view)) = (renderer, view.as_mut()) {
                renderer.follow(view, &scene);
            }
            history.push(scene.state.x.clone());
            frame += 1;
            result.frames = frame;
            result.held_frames = scene.robot.held_frames();
            if frame >= settings.max_frames {
                break 'episode;
            }
        }
    }
    if let Some(recorder) = recorder {
        recorder.finish()?;
    }
    let outcome = task.success.evaluate(&scene.body, &history);
    result.success = outcome.success();
    result.outcome = serde_json::to_value(&outcome).unwrap_or_default();
    Ok(())
}

/// An MCAP recording of a rollout, with both cameras encoded every frame
/// when there are cameras.
struct Recorder<'a> {
    mcap: McapEpisode,
    filming: Option<Filming<'a>>,
}

impl<'a> Recorder<'a> {
    fn new(
        path: &std::path::Path,
        renderer: Option<&'a Renderer>,
        scene: &Scene,
    ) -> Result<Self, Stop> {
        let other =
            |e: &dyn std::fmt::Display| Stop::Other(format!("recording {}: {e}", path.display()));
        Ok(Self {
            mcap: McapEpisode::create(path, FPS, renderer.is_some()).map_err(|e| other(&e))?,
            filming: match renderer {
                Some(renderer) => {
                    let state = renderer.start(scene).map_err(|e| other(&e))?;
                    Some(Filming::new(renderer, state).map_err(|e| other(&e))?)
                }
                None => None,
            },
        })
    }

    fn frame(&mut self, task: &Task, scene: &Scene, action: &[f32; 8]) -> Result<(), Stop> {
        let other = |e: &dyn std::fmt::Display| Stop::Other(format!("recording: {e}"));
        let samples = match self.filming.as_mut() {
            Some(filming) => Some(
                filming
                    .shoot(scene, &mut StageTimes::default())
                    .map_err(|e| other(&e))?,
            ),
            None => None,
        };
        self.mcap
            .frame(&FrameRecord {
                particles: &task.body.positions_in_original_order(&scene.state),
                state: &scene.robot.state(),
                action,
                environment: &task.keypoints.positions(&scene.state),
                cameras: samples.as_ref().map(|[f, w]| [&f[..], &w[..]]),
            })
            .map_err(|e| other(&e))
    }

    fn finish(self) -> Result<(), Stop> {
        self.mcap
            .finish()
            .map_err(|e| Stop::Other(format!("recording: {e}")))
    }
}
