//! From staged episodes to datasets: the episodes of one or more run folders
//! (the shards of one run) in state order; the successes split, the first
//! `train` into `train/` and the next `test` into `test/`, each in every
//! asked format; failed states kept as hard samples; the test and hard
//! states copied as perturbation folders for evaluation; and `stats.json`.
//! Each split is written beside its place and swapped in whole.

use crate::task::outcome::rates_by_rule;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::reference_check::{CheckError, CheckSpec, summarise};
use super::state_index::{Entry, SOURCE_FILE, read_written};
use super::warp_run::{read_lines, trajectory_file};
use crate::io::atomic::{WriteError, write_json, write_json_lines};
use crate::record::lerobot::{DatasetEpisode, DatasetError, DatasetInfo, fresh_dir};
use crate::record::lerobot_v3::write_v3;
use crate::record::lerobot_v21::write_v21;
use crate::record::staged::{
    EpisodeMeta, MCAP_FILE, StageError, StageTimes, read_staged, staged_dir,
};

/// Hard samples kept at most (pipeline.md).
pub const MAX_HARD_SAMPLES: usize = 200;
/// A run folder's perturbed states.
pub const STATES_DIR: &str = "states";
/// A run folder's trajectories.
pub const TRAJECTORIES_DIR: &str = "trajectories";
/// A run folder's wall time per stage, summed over its resumptions.
pub const STAGES_FILE: &str = "stages.json";

/// A dataset format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    /// LeRobot v3.0.
    LerobotV3,
    /// LeRobot v2.1.
    LerobotV21,
    /// One MCAP recording per episode.
    Mcap,
}

impl Format {
    /// The folder name, as written on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Format::LerobotV3 => "lerobot-v3",
            Format::LerobotV21 => "lerobot-v21",
            Format::Mcap => "mcap",
        }
    }

    /// Reads a comma-separated list of formats.
    pub fn parse_list(text: &str) -> Result<Vec<Format>, FormatListError> {
        let mut out = Vec::new();
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let format = [Format::LerobotV3, Format::LerobotV21, Format::Mcap]
                .into_iter()
                .find(|f| f.name() == part)
                .ok_or_else(|| FormatListError::Unknown(part.into()))?;
            if !out.contains(&format) {
                out.push(format);
            }
        }
        if out.is_empty() {
            return Err(FormatListError::Empty);
        }
        out.sort();
        Ok(out)
    }
}

/// Why a list of dataset formats was refused.
#[derive(Debug, Error, PartialEq)]
pub enum FormatListError {
    /// A name that is not a format.
    #[error("unknown format `{0}`: use lerobot-v3, lerobot-v21 or mcap, comma-separated")]
    Unknown(String),
    /// The list names no format.
    #[error("no format given: use lerobot-v3, lerobot-v21 or mcap, comma-separated")]
    Empty,
}

/// Wall time of a run folder's stages (seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageWallTimes {
    /// State perturbation.
    pub perturb_s: f64,
    /// Trajectory synthesis.
    pub warp_s: f64,
    /// Replay with rendering and recording.
    pub episodes_s: f64,
    /// The reference check (runs before it had none).
    #[serde(default)]
    pub check_s: f64,
}

impl std::ops::AddAssign for StageWallTimes {
    fn add_assign(&mut self, o: Self) {
        self.perturb_s += o.perturb_s;
        self.warp_s += o.warp_s;
        self.episodes_s += o.episodes_s;
        self.check_s += o.check_s;
    }
}

/// Reads a run folder's stage times (zero when none were written).
pub fn read_stage_times(run: &Path) -> StageWallTimes {
    std::fs::read_to_string(run.join(STAGES_FILE))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

/// Why datasets could not be assembled.
#[derive(Debug, Error)]
pub enum AssembleError {
    /// A staged episode could not be read.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// A dataset could not be written.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The reference check's files could not be read.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// Two run folders hold the same state.
    #[error("state {state} is staged in both {first} and {second}: are these shards of one run?")]
    Duplicate {
        /// The state.
        state: u64,
        /// One folder.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// MCAP was asked for but an episode was recorded without it.
    #[error("state {state} was recorded without MCAP; rerun it with --format including mcap")]
    NoMcap {
        /// The state.
        state: u64,
    },
    /// A file could not be copied or a folder swapped.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

/// What to assemble.
pub struct AssembleConfig<'a> {
    /// The task's instruction, stored as the dataset's task.
    pub task: &'a str,
    /// Successes for `train/`.
    pub train: usize,
    /// Successes for `test/` after those.
    pub test: usize,
    /// Dataset formats.
    pub formats: &'a [Format],
    /// Facts of the run recorded in `stats.json` as given (task, method, states asked for...).
    pub run: serde_json::Value,
    /// The reference check asked for, with the seed that chose its episodes.
    pub check: Option<(CheckSpec, u64)>,
}

/// What was assembled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Assembled {
    /// Episodes staged (states replayed).
    pub episodes: usize,
    /// Of those, successes.
    pub successes: usize,
    /// States in `train/`.
    pub train: Vec<u64>,
    /// States in `test/`.
    pub test: Vec<u64>,
    /// States kept as hard samples.
    pub hard: Vec<u64>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> AssembleError + '_ {
    move |source| AssembleError::Io {
        path: path.into(),
        source,
    }
}

/// Every staged episode of `runs`, by state, with its run folder.
fn gather(runs: &[PathBuf]) -> Result<BTreeMap<u64, (PathBuf, EpisodeMeta)>, AssembleError> {
    let mut all: BTreeMap<u64, (PathBuf, EpisodeMeta)> = BTreeMap::new();
    for run in runs {
        for (state, meta) in read_staged(run)? {
            if let Some((first, _)) = all.get(&state) {
                return Err(AssembleError::Duplicate {
                    state,
                    first: first.clone(),
                    second: run.clone(),
                });
            }
            all.insert(state, (run.clone(), meta));
        }
    }
    Ok(all)
}

/// Swaps `partial` in at `dest`, removing what was there.
fn swap_in(partial: &Path, dest: &Path) -> Result<(), AssembleError> {
    if dest.exists() {
        std::fs::remove_dir_all(dest).map_err(io(dest))?;
    }
    std::fs::rename(partial, dest).map_err(io(dest))
}

/// Copies the states `chosen` (with their index lines, the source and the
/// trajectories) into `dest` as a perturbation folder.
fn copy_states(chosen: &[(PathBuf, u64)], dest: &Path) -> Result<(), AssembleError> {
    let states_dir = dest.join(STATES_DIR);
    std::fs::create_dir_all(&states_dir).map_err(io(&states_dir))?;
    let mut lines: Vec<Entry> = Vec::new();
    let mut indices: BTreeMap<PathBuf, BTreeMap<u64, Entry>> = BTreeMap::new();
    for (run, state) in chosen {
        let from = run.join(STATES_DIR);
        if !indices.contains_key(run) {
            indices.insert(run.clone(), read_written(&from).unwrap_or_default());
            let source = from.join(SOURCE_FILE);
            if source.is_file() && !states_dir.join(SOURCE_FILE).exists() {
                std::fs::copy(&source, states_dir.join(SOURCE_FILE)).map_err(io(&source))?;
            }
        }
        let Some(entry) = indices[run].get(state) else {
            continue;
        };
        let file = entry.file.clone().unwrap_or_default();
        std::fs::copy(from.join(&file), states_dir.join(&file)).map_err(io(&from.join(&file)))?;
        let trajectory = run.join(TRAJECTORIES_DIR).join(trajectory_file(*state));
        if trajectory.is_file() {
            let to = dest.join(TRAJECTORIES_DIR);
            std::fs::create_dir_all(&to).map_err(io(&to))?;
            std::fs::copy(&trajectory, to.join(trajectory_file(*state)))
                .map_err(io(&trajectory))?;
        }
        lines.push(entry.clone());
    }
    Ok(write_json_lines(&states_dir.join("index.jsonl"), &lines)?)
}

/// Writes one split (`episodes` in order) into `out/name` in every format.
fn write_split(
    out: &Path,
    name: &str,
    config: &AssembleConfig,
    episodes: &[DatasetEpisode],
) -> Result<(), AssembleError> {
    let partial = out.join(format!(".{name}.partial"));
    fresh_dir(&partial)?;
    if let Some(info) = DatasetInfo::of(config.task, episodes)? {
        for format in config.formats {
            let root = partial.join(format.name());
            match format {
                Format::LerobotV3 => write_v3(&root, &info, episodes)?,
                Format::LerobotV21 => write_v21(&root, &info, episodes)?,
                Format::Mcap => {
                    std::fs::create_dir_all(&root).map_err(io(&root))?;
                    for (k, e) in episodes.iter().enumerate() {
                        if !e.meta.mcap {
                            return Err(AssembleError::NoMcap {
                                state: e.meta.state,
                            });
                        }
                        let from = staged_dir(&e.run, e.meta.state).join(MCAP_FILE);
                        std::fs::copy(&from, root.join(format!("episode_{k:06}.mcap")))
                            .map_err(io(&from))?;
                    }
                }
            }
        }
    }
    let chosen: Vec<(PathBuf, u64)> = episodes
        .iter()
        .map(|e| (e.run.clone(), e.meta.state))
        .collect();
    copy_states(&chosen, &partial)?;
    swap_in(&partial, &out.join(name))
}

/// Assembles the staged episodes of `runs` into `out`.
pub fn assemble(
    runs: &[PathBuf],
    out: &Path,
    config: &AssembleConfig,
) -> Result<Assembled, AssembleError> {
    let started = std::time::Instant::now();
    let all = gather(runs)?;
    let (successes, failures): (Vec<_>, Vec<_>) = all.iter().partition(|(_, (_, m))| m.success);
    let episode = |(_, (run, meta)): &(&u64, &(PathBuf, EpisodeMeta))| DatasetEpisode {
        run: run.clone(),
        meta: meta.clone(),
    };
    let train: Vec<DatasetEpisode> = successes.iter().take(config.train).map(episode).collect();
    let test: Vec<DatasetEpisode> = successes
        .iter()
        .skip(config.train)
        .take(config.test)
        .map(episode)
        .collect();
    std::fs::create_dir_all(out).map_err(io(out))?;
    write_split(out, "train", config, &train)?;
    write_split(out, "test", config, &test)?;
    let hard: Vec<&(&u64, &(PathBuf, EpisodeMeta))> =
        failures.iter().take(MAX_HARD_SAMPLES).collect();
    let partial = out.join(".hard.partial");
    fresh_dir(&partial)?;
    let chosen: Vec<(PathBuf, u64)> = hard
        .iter()
        .map(|(s, (run, _))| (run.clone(), **s))
        .collect();
    copy_states(&chosen, &partial)?;
    let reasons: BTreeMap<u64, &serde_json::Value> =
        hard.iter().map(|(s, (_, m))| (**s, &m.outcome)).collect();
    write_json(&partial.join("outcomes.json"), &reasons)?;
    swap_in(&partial, &out.join("hard"))?;
    let assembled = Assembled {
        episodes: all.len(),
        successes: successes.len(),
        train: train.iter().map(|e| e.meta.state).collect(),
        test: test.iter().map(|e| e.meta.state).collect(),
        hard: hard.iter().map(|(s, _)| **s).collect(),
    };
    let mut episode_times = StageTimes::default();
    for (_, meta) in all.values() {
        episode_times += meta.times;
    }
    let mut stage_times = StageWallTimes::default();
    let (mut perturbed, mut warp_failed) = (0, Vec::new());
    for run in runs {
        stage_times += read_stage_times(run);
        perturbed += read_written(&run.join(STATES_DIR)).map_or(0, |d| d.len());
        let lines = read_lines(&run.join(TRAJECTORIES_DIR)).unwrap_or_default();
        warp_failed.extend(
            lines
                .into_iter()
                .filter(|l| l.error.is_some())
                .map(|l| l.state),
        );
    }
    warp_failed.sort_unstable();
    let rate = |n: usize| {
        if all.is_empty() {
            0.0
        } else {
            n as f64 / all.len() as f64
        }
    };
    let mut stats = serde_json::json!({
        "run": config.run,
        "states_perturbed": perturbed,
        "warp_failures": warp_failed.len(),
        "warp_failed_states": warp_failed,
        "episodes": all.len(),
        "successes": successes.len(),
        "failures": failures.len(),
        "synthesis_success_rate": rate(successes.len()),
        "success_by_rule": rates_by_rule(all.values().map(|(_, m)| &m.outcome)),
        "train": assembled.train.len(),
        "test": assembled.test.len(),
        "train_asked": config.train,
        "test_asked": config.test,
        "hard_samples": assembled.hard.len(),
        "formats": config.formats.iter().map(|f| f.name()).collect::<Vec<_>>(),
        "stage_wall_time_s": {
            "perturb": stage_times.perturb_s,
            "warp": stage_times.warp_s,
            "episodes": stage_times.episodes_s,
            "check": stage_times.check_s,
            "assemble": started.elapsed().as_secs_f64(),
        },
        "episode_time_s": episode_times,
        "states": assembled,
    });
    if let Some((spec, seed)) = config.check {
        let mut staged: BTreeMap<&PathBuf, Vec<u64>> = BTreeMap::new();
        for (state, (run, _)) in &all {
            staged.entry(run).or_default().push(*state);
        }
        let runs: Vec<(PathBuf, Vec<u64>)> = staged
            .into_iter()
            .map(|(run, states)| (run.clone(), states))
            .collect();
        stats["reference_check"] =
            serde_json::to_value(summarise(&runs, spec, seed)?).unwrap_or_default();
    }
    write_json(&out.join("stats.json"), &stats)?;
    Ok(assembled)
}
