//! Closed-loop evaluation of a policy on held-out states: workers each
//! hold one policy connection and run episodes from a shared queue; every
//! finished episode is appended to `episodes.jsonl` at once, and
//! `summary.json` is written at the end.

pub mod images;
pub mod merge;
pub mod openpi;
pub mod results;
pub mod rollout;
pub mod states;

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::io::atomic::write_atomically;
use crate::ipc::policy_client::Iox2Policy;
use crate::pipeline::perturb_run::Shard;
use crate::policy::{PolicyClient, PolicyError};
use crate::render::{Renderer, RendererKind};
use crate::robot::controller::IkRule;
use crate::sim::body::ParticleState;
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};
use crate::task::spec::Task;
use deformgen_ipc_schemas::services::policy::PolicyRequestHeader;
use openpi::OpenPiPolicy;
use results::{EpisodeResult, RunHead, Summary};
use rollout::{RolloutJob, RolloutParts, RolloutSettings, rollout};

/// The per-episode results file.
pub const EPISODES_FILE: &str = "episodes.jsonl";
/// The summary file.
pub const SUMMARY_FILE: &str = "summary.json";
/// The folder of MCAP recordings.
pub const ROLLOUTS_DIR: &str = "rollouts";

/// Where the policy is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PolicyAddress {
    /// An iceoryx2 service (`iox2:SERVICE`).
    Iox2(String),
    /// An OpenPI websocket server (`ws://HOST:PORT`).
    Websocket(String),
}

impl FromStr for PolicyAddress {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if let Some(service) = s.strip_prefix("iox2:") {
            if service.is_empty() {
                return Err("iox2: needs a service name, as iox2:deformgen/RUN/policy".into());
            }
            return Ok(Self::Iox2(service.into()));
        }
        if s.starts_with("ws://") {
            return Ok(Self::Websocket(s.into()));
        }
        Err(format!(
            "policy `{s}` is neither iox2:SERVICE nor ws://HOST:PORT"
        ))
    }
}

impl std::fmt::Display for PolicyAddress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Iox2(service) => write!(f, "iox2:{service}"),
            Self::Websocket(url) => f.write_str(url),
        }
    }
}

impl PolicyAddress {
    /// Connects for observations like `header`.
    pub fn connect(
        &self,
        header: &PolicyRequestHeader,
        timeout: Duration,
    ) -> Result<Box<dyn PolicyClient>, PolicyError> {
        Ok(match self {
            Self::Iox2(service) => Box::new(Iox2Policy::connect(
                service,
                header.payload_bytes(),
                timeout,
            )?),
            Self::Websocket(url) => Box::new(OpenPiPolicy::connect(url, timeout)?),
        })
    }
}

/// An evaluation protocol.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// The released code's: 30 settling frames, 900 policy frames, one
    /// rollout per test state, the released rules deciding.
    #[default]
    Released,
    /// Ours before: 480 policy frames, the task file's rules.
    Default,
}

impl crate::names::Named for Protocol {
    const ALL: &'static [Self] = &[Self::Released, Self::Default];

    fn name(self) -> &'static str {
        match self {
            Protocol::Released => "released",
            Protocol::Default => "default",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Protocol::Released => {
                "The released code's: 30 settling frames, 900 policy frames, one rollout per test state, the released rules deciding"
            }
            Protocol::Default => "Ours before: 480 policy frames, the task file's rules",
        }
    }
}

impl Protocol {
    /// How the arm answers an action whose pose its IK does not reach:
    /// the released controller takes near misses and holds at far ones.
    pub fn ik_rule(self) -> IkRule {
        match self {
            Protocol::Released => IkRule::Released,
            Protocol::Default => IkRule::Refuse,
        }
    }

    /// Policy frames per episode.
    pub fn policy_frames(self) -> usize {
        match self {
            Protocol::Released => 900,
            Protocol::Default => 480,
        }
    }
}

/// How to evaluate.
#[derive(Clone, Debug)]
pub struct EvalConfig {
    /// The protocol the run follows (recorded in the summary).
    pub protocol: Protocol,
    /// The policy.
    pub policy: PolicyAddress,
    /// Episodes to run (state `e mod states` for episode `e`).
    pub episodes: u64,
    /// The share of those episodes this run makes (episodes e with e mod n = i).
    pub shard: Shard,
    /// The results folder.
    pub out: PathBuf,
    /// Actions executed per observation.
    pub replan: usize,
    /// Frames per episode.
    pub max_frames: usize,
    /// Record every rollout as MCAP in `out/rollouts/`.
    pub record: bool,
    /// How long to wait for each answer.
    pub timeout: Duration,
    /// Parallel episodes, each with its own connection.
    pub workers: usize,
    /// Stop at the first episode the policy fails.
    pub fail_fast: bool,
    /// The simulator of every episode (its thread count is ignored).
    pub simulator: SimulatorConfig,
    /// The images the policy is shown.
    pub images: images::ObservationImages,
}

impl EvalConfig {
    /// The episodes this run makes: those of its shard, in order.
    pub fn episode_numbers(&self) -> impl Iterator<Item = u64> + use<> {
        let shard = self.shard;
        (0..self.episodes).filter(move |&e| shard.owns(e))
    }
}

/// Why an evaluation could not run.
#[derive(Debug, Error)]
pub enum EvalError {
    /// The results folder holds an evaluation already.
    #[error("{0} already holds an evaluation: give another --out or remove it")]
    Exists(PathBuf),
    /// Nothing to do.
    #[error("--episodes and --workers must be at least 1, --replan at least 1")]
    Zero,
    /// The shard has no episode.
    #[error("shard {index}/{count} has no episode of the {episodes} asked for: use fewer shards")]
    EmptyShard {
        /// The shard.
        index: u64,
        /// Shards in all.
        count: u64,
        /// Episodes of the whole run.
        episodes: u64,
    },
    /// The policy cannot be used.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A results file could not be written.
    #[error("could not write {path}: {detail}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        detail: String,
    },
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
}

fn write_error(path: &Path) -> impl Fn(&dyn std::fmt::Display) -> EvalError + '_ {
    move |e| EvalError::Write {
        path: path.into(),
        detail: e.to_string(),
    }
}

/// The header of `task`'s observations: the renderer's images (none
/// without one) and the task's keypoints.
pub fn observation_header(task: &Task, renderer: Option<&Renderer>) -> PolicyRequestHeader {
    let size = renderer.map_or((0, 0), Renderer::size);
    PolicyRequestHeader::new(0, 0, 0.0, [0.0; 8], size, &task.spec.description)
        .with_keypoints(task.keypoints.len())
}

/// Evaluates the policy of `config` on `states` of `task`, with the
/// renderer's images if there is one; `on_episode` sees every result as it
/// is written.
pub fn evaluate(
    task: &Task,
    renderer: Option<&Renderer>,
    states: &[(u64, ParticleState)],
    config: &EvalConfig,
    mut on_episode: impl FnMut(&EpisodeResult),
) -> Result<Summary, EvalError> {
    if config.episodes == 0 || config.workers == 0 || config.replan == 0 || states.is_empty() {
        return Err(EvalError::Zero);
    }
    let owned: Vec<u64> = config.episode_numbers().collect();
    if owned.is_empty() {
        return Err(EvalError::EmptyShard {
            index: config.shard.index,
            count: config.shard.count,
            episodes: config.episodes,
        });
    }
    let episodes_path = config.out.join(EPISODES_FILE);
    if episodes_path.exists() || config.out.join(SUMMARY_FILE).exists() {
        return Err(EvalError::Exists(config.out.clone()));
    }
    // A missing or incompatible policy stops the run before anything is written.
    let observation = observation_header(task, renderer);
    drop(config.policy.connect(&observation, config.timeout)?);
    std::fs::create_dir_all(&config.out).map_err(|e| write_error(&config.out)(&e))?;
    if config.record {
        let dir = config.out.join(ROLLOUTS_DIR);
        std::fs::create_dir_all(&dir).map_err(|e| write_error(&dir)(&e))?;
    }
    let mut lines = std::fs::OpenOptions::new()
        .create_new(true)
        .append(true)
        .open(&episodes_path)
        .map_err(|e| write_error(&episodes_path)(&e))?;
    let started = Instant::now();
    let workers = config.workers.min(owned.len());
    let queue = Mutex::new(owned.into_iter());
    let stop = AtomicBool::new(false);
    let stopped: Mutex<Option<String>> = Mutex::new(None);
    let sim_config = SimulatorConfig {
        threads: 1,
        ..config.simulator
    };
    let (sender, receiver) = mpsc::channel::<EpisodeResult>();
    let mut results = Vec::new();
    let simulators = Simulator::for_workers(sim_config, workers)?;
    std::thread::scope(|scope| -> Result<(), EvalError> {
        for mut simulator in simulators {
            let sender = sender.clone();
            let (queue, stop, stopped) = (&queue, &stop, &stopped);
            scope.spawn(move || {
                let mut client: Option<Box<dyn PolicyClient>> = None;
                while !stop.load(Ordering::Relaxed) {
                    let next = queue.lock().map(|mut q| q.next()).unwrap_or(None);
                    let Some(episode) = next else { break };
                    let (state_index, state) = &states[(episode % states.len() as u64) as usize];
                    let settings = RolloutSettings {
                        ik_rule: config.protocol.ik_rule(),
                        images: config.images,
                        replan: config.replan,
                        max_frames: config.max_frames,
                        mcap: config.record.then(|| {
                            config
                                .out
                                .join(ROLLOUTS_DIR)
                                .join(format!("episode_{episode:06}.mcap"))
                        }),
                    };
                    let job = RolloutJob {
                        episode,
                        state_index: *state_index,
                        state: state.clone(),
                    };
                    let connected = match client.take() {
                        Some(c) => Ok(c),
                        None => config.policy.connect(&observation, config.timeout),
                    };
                    let (result, failed) = match connected {
                        Ok(mut policy) => {
                            let parts = RolloutParts {
                                task,
                                renderer,
                                simulator: &mut simulator,
                                policy: policy.as_mut(),
                            };
                            let run = rollout(parts, job, &settings);
                            let failed = run.policy_error.is_some();
                            // A connection that failed mid-episode is not trusted again.
                            if !failed {
                                client = Some(policy);
                            }
                            (run.result, failed)
                        }
                        Err(e) => (unconnected(&job, &e), true),
                    };
                    if failed && config.fail_fast {
                        stop.store(true, Ordering::Relaxed);
                        if let Ok(mut s) = stopped.lock() {
                            s.get_or_insert_with(|| {
                                format!(
                                    "--fail-fast: episode {episode}: {}",
                                    result.reason.clone().unwrap_or_default()
                                )
                            });
                        }
                    }
                    if sender.send(result).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        for result in receiver {
            let mut line =
                serde_json::to_string(&result).map_err(|e| write_error(&episodes_path)(&e))?;
            line.push('\n');
            lines
                .write_all(line.as_bytes())
                .and_then(|_| lines.flush())
                .map_err(|e| write_error(&episodes_path)(&e))?;
            on_episode(&result);
            results.push(result);
        }
        Ok(())
    })?;
    let summary = summarise(
        task,
        config,
        renderer.map(Renderer::kind),
        &results,
        started.elapsed().as_secs_f64(),
        stopped.into_inner().unwrap_or(None),
    );
    let path = config.out.join(SUMMARY_FILE);
    write_atomically(&path, |w| {
        serde_json::to_writer_pretty(&mut *w, &summary).map_err(std::io::Error::other)?;
        writeln!(w)
    })
    .map_err(|e| write_error(&path)(&e))?;
    Ok(summary)
}

/// The result of an episode whose connection could not be made.
fn unconnected(job: &RolloutJob, e: &PolicyError) -> EpisodeResult {
    EpisodeResult {
        reason: Some(e.to_string()),
        policy_fault: true,
        ..EpisodeResult::start(job.episode, job.state_index)
    }
}

fn summarise(
    task: &Task,
    config: &EvalConfig,
    renderer: Option<RendererKind>,
    results: &[EpisodeResult],
    wall_s: f64,
    stopped: Option<String>,
) -> Summary {
    let head = RunHead {
        task: task.spec.name.clone(),
        policy: config.policy.to_string(),
        episodes_requested: config.episode_numbers().count() as u64,
        replan: config.replan,
        max_frames: config.max_frames,
        protocol: config.protocol,
        images: renderer.is_some().then_some(config.images),
        renderer,
        shard: (config.shard != Shard::ALL).then_some([config.shard.index, config.shard.count]),
    };
    Summary::of(head, results, wall_s, stopped)
}
