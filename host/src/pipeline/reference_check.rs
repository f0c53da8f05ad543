//! `generate --check`: a share of a run's episodes, chosen by seed,
//! executed again from the same start state under the same trajectory by
//! the run's own integrator and by the reference; each episode's verdicts
//! under every rule and the Chamfer distance between the two every 30th
//! frame are kept in `reference_check/`, one file an episode (a rerun
//! checks only what is missing), and summarised into `stats.json`.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;
use thiserror::Error;

use super::progress::{Progress, ProgressSink};
use super::record_episode::{SETTLE_FRAMES, settle};
use super::work_queue::drain;
use crate::analysis::chamfer::{chamfer_distance, extent};
use crate::episode::replay::replay_scene;
use crate::episode::scene::Scene;
use crate::io::atomic::{WriteError, write_json};
use crate::names::Named;
use crate::record::stats::quantile;
use crate::robot::controller::IkRule;
use crate::sim::body::ParticleState;
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};
use crate::task::spec::Task;

/// The folder of a run that holds the checked episodes.
pub const CHECK_DIR: &str = "reference_check";
/// The stage that checks episodes, as progress names it.
pub const CHECK_STAGE: &str = "check";
/// Frames between compared frames.
const EVERY: usize = 30;
/// The share checked when `--check` names none.
const DEFAULT_FRACTION: f64 = 0.1;

/// What `--check INTEGRATOR[:FRACTION]` asks for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckSpec {
    /// The reference integrator episodes are executed again with.
    pub integrator: IntegratorKind,
    /// The share of the run's episodes checked, in (0, 1].
    pub fraction: f64,
}

impl FromStr for CheckSpec {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (name, fraction) = match text.split_once(':') {
            Some((name, fraction)) => (name, Some(fraction)),
            None => (text, None),
        };
        let integrator = IntegratorKind::of_name(name).ok_or_else(|| {
            format!(
                "unknown integrator `{name}` in `{text}`: give INTEGRATOR[:FRACTION] with one of {}",
                IntegratorKind::names()
            )
        })?;
        let fraction = match fraction {
            None => DEFAULT_FRACTION,
            Some(f) => f
                .parse::<f64>()
                .ok()
                .filter(|f| *f > 0.0 && *f <= 1.0)
                .ok_or_else(|| {
                    format!("the share `{f}` in `{text}` is not a number in (0, 1]: give, say, {name}:0.1")
                })?,
        };
        Ok(Self {
            integrator,
            fraction,
        })
    }
}

impl CheckSpec {
    /// Refuses checking a run on `run` against the same integrator.
    pub fn against(self, run: IntegratorKind) -> Result<(), CheckError> {
        match run == self.integrator {
            true => Err(CheckError::SameIntegrator(run)),
            false => Ok(()),
        }
    }
}

impl fmt::Display for CheckSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.integrator, self.fraction)
    }
}

/// Why episodes could not be checked (the run stops; a diverging or
/// refused episode is a result, not an error).
#[derive(Debug, Error)]
pub enum CheckError {
    /// The run already uses the reference.
    #[error(
        "--check {0}: the run's integrator is {0} already; check against another integrator, or generate with --integrator xpbd"
    )]
    SameIntegrator(IntegratorKind),
    /// A simulator could not be made.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
    /// A checked episode could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A checked episode's file is not one.
    #[error("{path}: {why}; remove it to check the episode again")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
}

/// One integrator's execution of an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Execution {
    /// The integrator.
    pub integrator: IntegratorKind,
    /// The deciding rule's verdict.
    pub success: bool,
    /// Every rule's verdict (empty when the episode stopped short).
    pub success_by_rule: BTreeMap<String, bool>,
    /// Why the episode stopped short: a refused command, a divergence.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stopped: Option<String>,
    /// Frames stepped after settling.
    pub frames: usize,
    /// Wall time (seconds).
    pub seconds: f64,
}

impl Execution {
    /// The verdict of `rule`; a rule without one (the episode stopped short) failed.
    fn verdict(&self, rule: &str) -> bool {
        self.success_by_rule.get(rule).copied().unwrap_or(false)
    }
}

/// The Chamfer distance between the two executions at one frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FrameDistance {
    /// The frame after settling (from 0).
    pub frame: usize,
    /// The distance relative to the object's extent at the start.
    pub of_extent: f32,
    /// The object's centroid under each integrator: the run's, the reference's (metres).
    pub centroids: [[f32; 3]; 2],
}

/// One checked episode, as `reference_check/state_NNNNNN.json` holds it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckedEpisode {
    /// The state.
    pub state: u64,
    /// The run's own integrator's execution.
    pub run: Execution,
    /// The reference's.
    pub reference: Execution,
    /// The diagonal of the object's bounding box as the run's integrator
    /// settled it (metres).
    pub extent_m: f32,
    /// The Chamfer distance between the two settled start states, relative
    /// to the extent: how far the settling alone parts them.
    pub settled_of_extent: f32,
    /// The Chamfer distance every 30th frame and at the last frame both reached.
    pub frames: Vec<FrameDistance>,
}

impl CheckedEpisode {
    /// The rules either execution judged.
    fn rules(&self) -> BTreeSet<&str> {
        let run = self.run.success_by_rule.keys();
        run.chain(self.reference.success_by_rule.keys())
            .map(String::as_str)
            .collect()
    }

    /// Whether the two deciding verdicts agree.
    pub fn agrees(&self) -> bool {
        self.run.success == self.reference.success
    }
}

/// The file of state `state`'s check.
fn check_file(state: u64) -> String {
    format!("state_{state:06}.json")
}

/// A 64-bit mix of `seed` and `state` (splitmix64's finaliser, twice).
fn rank(seed: u64, state: u64) -> u64 {
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    mix(seed ^ mix(state))
}

/// The states of `states` checked at `fraction` under `seed`: the
/// ceiling of that share, those that rank first under the seed, ascending.
pub fn chosen(states: &[u64], seed: u64, fraction: f64) -> Vec<u64> {
    let count = (states.len() as f64 * fraction).ceil() as usize;
    let mut ranked: Vec<(u64, u64)> = states.iter().map(|&s| (rank(seed, s), s)).collect();
    ranked.sort_unstable();
    let mut chosen: Vec<u64> = ranked.into_iter().take(count).map(|(_, s)| s).collect();
    chosen.sort_unstable();
    chosen
}

/// The checked episodes in `run`, by state (a file that is not one is an error).
pub fn read_checked(run: &Path) -> Result<BTreeMap<u64, CheckedEpisode>, CheckError> {
    let dir = run.join(CHECK_DIR);
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(out);
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.extension().is_none_or(|e| e != "json") {
            continue;
        }
        let corrupt = |why: String| CheckError::Corrupt {
            path: path.clone(),
            why,
        };
        let text = std::fs::read_to_string(&path).map_err(|e| corrupt(e.to_string()))?;
        let checked: CheckedEpisode =
            serde_json::from_str(&text).map_err(|e| corrupt(e.to_string()))?;
        out.insert(checked.state, checked);
    }
    Ok(out)
}

/// What one execution left: the settled start, the compared frames, the verdicts.
struct Executed {
    settled: Vec<Vec3>,
    frames: Vec<(usize, Vec<Vec3>)>,
    execution: Execution,
}

/// Executes `commands` from `state` as `record_episode` does (settling
/// under the first command, then a frame a command), keeping every 30th
/// frame's positions and the last.
fn execute(
    task: &Task,
    state: ParticleState,
    commands: &[[f32; 8]],
    ik_rule: IkRule,
    simulator: &mut Simulator,
) -> Executed {
    let started = Instant::now();
    let mut executed = Executed {
        settled: Vec::new(),
        frames: Vec::new(),
        execution: Execution {
            integrator: simulator.kind(),
            success: false,
            success_by_rule: BTreeMap::new(),
            stopped: None,
            frames: 0,
            seconds: 0.0,
        },
    };
    let stopped = run_frames(task, state, commands, ik_rule, simulator, &mut executed);
    executed.execution.stopped = stopped.err();
    executed.execution.seconds = started.elapsed().as_secs_f64();
    executed
}

/// The frames of [`execute`]; an early end gives why.
fn run_frames(
    task: &Task,
    state: ParticleState,
    commands: &[[f32; 8]],
    ik_rule: IkRule,
    simulator: &mut Simulator,
    executed: &mut Executed,
) -> Result<(), String> {
    let first = commands.first().ok_or("the trajectory has no frames")?;
    let mut scene = Scene::new(task, state).map_err(|e| e.to_string())?;
    scene.robot.set_ik_rule(ik_rule);
    settle(&mut scene, simulator, first, SETTLE_FRAMES)
        .map_err(|(frame, e)| format!("settling frame {frame}: {e}"))?;
    executed.settled = scene.state.x.clone();
    let (frames, reached) = (&mut executed.frames, &mut executed.execution.frames);
    let episode = replay_scene(task, scene, simulator, commands, |frame, scene| {
        *reached = frame + 1;
        if frame % EVERY == 0 || frame + 1 == commands.len() {
            frames.push((frame, scene.state.x.clone()));
        }
    })
    .map_err(|e| e.to_string())?;
    executed.execution.success = episode.outcome.success();
    executed.execution.success_by_rule = episode
        .outcome
        .success_by_rule
        .iter()
        .map(|(rule, ok)| (rule.to_string(), *ok))
        .collect();
    Ok(())
}

/// The mean of `points`.
fn centroid(points: &[Vec3]) -> [f32; 3] {
    let sum = points.iter().fold(Vec3::ZERO, |s, p| s + *p);
    (sum / points.len().max(1) as f32).to_array()
}

/// The two executions of one episode compared.
fn compare(state: u64, run: Executed, reference: Executed) -> CheckedEpisode {
    let extent_m = extent(&run.settled);
    let relative = |a: &[Vec3], b: &[Vec3]| match extent_m > 0.0 {
        true => chamfer_distance(a, b) / extent_m,
        false => f32::INFINITY,
    };
    let settled_of_extent = match run.settled.is_empty() || reference.settled.is_empty() {
        true => f32::INFINITY,
        false => relative(&run.settled, &reference.settled),
    };
    let frames = run
        .frames
        .iter()
        .zip(&reference.frames)
        .map(|((frame, a), (_, b))| FrameDistance {
            frame: *frame,
            of_extent: relative(a, b),
            centroids: [centroid(a), centroid(b)],
        })
        .collect();
    CheckedEpisode {
        state,
        run: run.execution,
        reference: reference.execution,
        extent_m,
        settled_of_extent,
        frames,
    }
}

/// How episodes are checked.
pub struct CheckJob<'a> {
    /// The task (with the run's deciding rule).
    pub task: &'a Task,
    /// The run's simulator settings (its thread count is ignored).
    pub run: SimulatorConfig,
    /// What to check against, and how much.
    pub spec: CheckSpec,
    /// How the arm answers a command its IK does not reach.
    pub ik_rule: IkRule,
}

impl CheckJob<'_> {
    /// Refuses a check of an integrator against itself.
    pub fn validate(&self) -> Result<(), CheckError> {
        self.spec.against(self.run.integrator)
    }
}

/// The checks of `todo` (state, start state, commands) in `run`, `workers`
/// at a time, each written as soon as it is done; with fewer episodes than
/// workers, each episode's simulators share the idle workers' threads (the
/// integrators give the same bits at any thread count).
pub fn check_episodes(
    job: &CheckJob,
    todo: Vec<(u64, ParticleState, Vec<[f32; 8]>)>,
    run: &Path,
    workers: usize,
    progress: ProgressSink,
) -> Result<(), CheckError> {
    job.validate()?;
    let stage = || CHECK_STAGE.to_string();
    progress(Progress::Started {
        stage: stage(),
        unit: "episodes",
        total: todo.len() as u64,
    });
    let jobs = workers.clamp(1, todo.len().max(1));
    let threads = (workers / jobs).max(1);
    let own = SimulatorConfig { threads, ..job.run };
    let reference = SimulatorConfig {
        integrator: job.spec.integrator,
        substeps: None,
        ..own
    };
    let mut pairs = Vec::with_capacity(jobs);
    for _ in 0..jobs {
        pairs.push((Simulator::new(own)?, Simulator::new(reference)?));
    }
    let dir = run.join(CHECK_DIR);
    std::fs::create_dir_all(&dir).map_err(|source| WriteError::Io {
        path: dir.clone(),
        source,
    })?;
    let checked = drain(
        todo,
        pairs,
        |(own, reference), (state, start, commands): (u64, ParticleState, Vec<[f32; 8]>)| {
            let ran = execute(job.task, start.clone(), &commands, job.ik_rule, own);
            let referred = execute(job.task, start, &commands, job.ik_rule, reference);
            let checked = compare(state, ran, referred);
            write_json(&dir.join(check_file(state)), &checked)?;
            progress(Progress::Advanced { stage: stage() });
            Ok::<(), CheckError>(())
        },
    );
    progress(Progress::Finished { stage: stage() });
    checked
}

/// Quantiles of a set of distances (interpolated between ranks).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// The median.
    pub p50: f64,
    /// The 95th percentile.
    pub p95: f64,
    /// The largest.
    pub max: f64,
}

impl Spread {
    fn of(mut values: Vec<f64>) -> Option<Self> {
        values.retain(|v| !v.is_nan());
        values.sort_by(f64::total_cmp);
        let max = *values.last()?;
        Some(Self {
            p50: quantile(&values, 0.5),
            p95: quantile(&values, 0.95),
            max,
        })
    }
}

/// A run's check, as `stats.json` records it under `reference_check`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckSummary {
    /// The run's integrator (none when no episode is checked yet).
    pub integrator: Option<IntegratorKind>,
    /// The reference it was checked against.
    pub reference: IntegratorKind,
    /// The share asked for.
    pub fraction: f64,
    /// The episodes chosen for the check.
    pub chosen: usize,
    /// Of those, checked (the rest were not reached: the run was cut short).
    pub episodes: usize,
    /// The share of checked episodes whose deciding verdicts agree.
    pub verdict_agreement: f64,
    /// The same share under each rule of the task.
    pub agreement_by_rule: BTreeMap<String, f64>,
    /// Successes under the deciding rule: the run's integrator's, the reference's.
    pub successes: [usize; 2],
    /// The states whose deciding verdicts part.
    pub disagreeing_states: Vec<u64>,
    /// The Chamfer distance relative to the extent over every compared frame.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub chamfer_of_extent: Option<Spread>,
    /// The same over the settled start states alone.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub settled_of_extent: Option<Spread>,
}

/// The summary of the checks of `runs` (each run folder, one or the
/// shards of one run, with the states it staged): of the states
/// [`chosen`] picks in each.
pub fn summarise(
    runs: &[(PathBuf, Vec<u64>)],
    spec: CheckSpec,
    seed: u64,
) -> Result<CheckSummary, CheckError> {
    let mut picked = Vec::new();
    let mut chosen_count = 0;
    for (run, staged) in runs {
        let checked = read_checked(run)?;
        let chosen = chosen(staged, seed, spec.fraction);
        chosen_count += chosen.len();
        picked.extend(chosen.iter().filter_map(|s| checked.get(s).cloned()));
    }
    let share = |n: usize| n as f64 / picked.len().max(1) as f64;
    let rules: BTreeSet<String> = picked
        .iter()
        .flat_map(|c| c.rules().into_iter().map(String::from))
        .collect();
    let agreement_by_rule = rules
        .into_iter()
        .map(|rule| {
            let agree = picked
                .iter()
                .filter(|c| c.run.verdict(&rule) == c.reference.verdict(&rule))
                .count();
            (rule, share(agree))
        })
        .collect();
    let all_frames = picked
        .iter()
        .flat_map(|c| c.frames.iter().map(|f| f.of_extent as f64))
        .collect();
    Ok(CheckSummary {
        integrator: picked.first().map(|c| c.run.integrator),
        reference: spec.integrator,
        fraction: spec.fraction,
        chosen: chosen_count,
        episodes: picked.len(),
        verdict_agreement: share(picked.iter().filter(|c| c.agrees()).count()),
        agreement_by_rule,
        successes: [
            picked.iter().filter(|c| c.run.success).count(),
            picked.iter().filter(|c| c.reference.success).count(),
        ],
        disagreeing_states: picked
            .iter()
            .filter(|c| !c.agrees())
            .map(|c| c.state)
            .collect(),
        chamfer_of_extent: Spread::of(all_frames),
        settled_of_extent: Spread::of(picked.iter().map(|c| c.settled_of_extent as f64).collect()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_check_is_parsed_or_refused_by_name() {
        let spec: CheckSpec = "phystwin".parse().unwrap();
        assert_eq!(spec.integrator, IntegratorKind::Phystwin);
        assert_eq!(spec.fraction, 0.1);
        let half: CheckSpec = "pd:0.5".parse().unwrap();
        assert_eq!((half.integrator, half.fraction), (IntegratorKind::Pd, 0.5));
        assert_eq!(half.to_string().parse::<CheckSpec>().unwrap(), half);
        assert!(
            "mujoco"
                .parse::<CheckSpec>()
                .unwrap_err()
                .contains("phystwin, xpbd")
        );
        for share in ["0", "1.5", "half", "-0.1"] {
            let message = format!("phystwin:{share}")
                .parse::<CheckSpec>()
                .unwrap_err();
            assert!(message.contains("(0, 1]"), "{message}");
        }
    }

    #[test]
    fn the_choice_is_the_share_rounded_up_and_fixed_by_the_seed() {
        let states: Vec<u64> = (0..40).collect();
        let tenth = chosen(&states, 7, 0.1);
        assert_eq!(tenth.len(), 4);
        assert_eq!(
            tenth,
            chosen(&states, 7, 0.1),
            "the same seed, the same choice"
        );
        assert_ne!(
            tenth,
            chosen(&states, 8, 0.1),
            "another seed, another choice"
        );
        assert_eq!(chosen(&states[..3], 7, 0.1).len(), 1, "at least one");
        assert_eq!(chosen(&states, 7, 1.0), states);
        // A larger share keeps every state a smaller one chose.
        let half = chosen(&states, 7, 0.5);
        assert!(tenth.iter().all(|s| half.contains(s)));
    }

    fn execution(integrator: IntegratorKind, verdicts: &[(&str, bool)]) -> Execution {
        Execution {
            integrator,
            success: verdicts.first().is_some_and(|(_, ok)| *ok),
            success_by_rule: verdicts
                .iter()
                .map(|(r, ok)| (r.to_string(), *ok))
                .collect(),
            stopped: None,
            frames: 10,
            seconds: 0.0,
        }
    }

    #[test]
    fn the_summary_counts_agreement_by_rule_and_the_distances() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(dir.path().join(CHECK_DIR)).unwrap();
        let episodes = [
            (
                [("a", true), ("b", true)],
                [("a", true), ("b", false)],
                0.01,
            ),
            (
                [("a", false), ("b", false)],
                [("a", true), ("b", false)],
                0.03,
            ),
        ];
        for (state, (run, reference, distance)) in episodes.into_iter().enumerate() {
            let checked = CheckedEpisode {
                state: state as u64,
                run: execution(IntegratorKind::Xpbd, &run),
                reference: execution(IntegratorKind::Phystwin, &reference),
                extent_m: 1.0,
                settled_of_extent: 0.001,
                frames: vec![FrameDistance {
                    frame: 0,
                    of_extent: distance,
                    centroids: [[0.0; 3]; 2],
                }],
            };
            let file = dir.path().join(CHECK_DIR).join(check_file(state as u64));
            write_json(&file, &checked).unwrap();
        }
        let spec = CheckSpec {
            integrator: IntegratorKind::Phystwin,
            fraction: 1.0,
        };
        let runs = [(dir.path().to_path_buf(), vec![0, 1, 2])];
        let summary = summarise(&runs, spec, 0).unwrap();
        assert_eq!(
            (summary.chosen, summary.episodes),
            (3, 2),
            "state 2 unchecked"
        );
        assert_eq!(summary.verdict_agreement, 0.5);
        assert_eq!(summary.disagreeing_states, vec![1]);
        assert_eq!(summary.agreement_by_rule["a"], 0.5);
        assert_eq!(summary.agreement_by_rule["b"], 0.5);
        assert_eq!(summary.successes, [1, 2]);
        let spread = summary.chamfer_of_extent.unwrap();
        assert!((spread.max - 0.03).abs() < 1e-6 && (spread.p50 - 0.02).abs() < 1e-6);
        // A file that is not a check is named.
        std::fs::write(dir.path().join(CHECK_DIR).join(check_file(2)), "{").unwrap();
        let error = summarise(&runs, spec, 0).unwrap_err();
        assert!(error.to_string().contains("state_000002.json"), "{error}");
    }
}
