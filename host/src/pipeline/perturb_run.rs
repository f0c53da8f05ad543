//! A perturbation run: states `0..count` of one strategy (this shard's
//! share), made by parallel workers, each written atomically with its line
//! in `index.jsonl`, beside the source state (`source.npy`) and the run's
//! inputs (`inputs.json`). States already written are skipped, so a killed
//! run resumes; states another run made from the same inputs with the same
//! seeds can be copied instead of made again; the plugin is refreshed
//! before every job, so a rebuilt library takes over between two jobs.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Instant;
use thiserror::Error;

use super::perturb::{JobError, Made, PrepareError, Source};
use super::progress::{Progress, ProgressSink};
use super::run_inputs::{InputsReadError, RunInputs};
use super::state_index::{
    Entry, INDEX_FILE, PluginId, SOURCE_FILE, StateIndex, read_written, state_file,
};
use crate::analysis::plausibility::Bounds;
use crate::io::atomic::{WriteError, write_atomically};
use crate::io::npy::write_f32;
use crate::plugin::hot_swap::{HotPlugin, Refresh, kept_note, swapped_note};
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};

/// This run's share of the indices: those equal to `index` modulo `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which share (from 0).
    pub index: u64,
    /// How many shares.
    pub count: u64,
}

impl Shard {
    /// The whole run.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// Whether state `i` belongs to this shard.
    pub fn owns(&self, i: u64) -> bool {
        i % self.count == self.index
    }
}

impl FromStr for Shard {
    type Err = String;

    /// Reads `i/n`, with `0 <= i < n`.
    fn from_str(s: &str) -> Result<Self, String> {
        let parsed = s
            .split_once('/')
            .and_then(|(i, n)| Some((i.trim().parse().ok()?, n.trim().parse().ok()?)));
        match parsed {
            Some((index, count)) if index < count => Ok(Shard { index, count }),
            _ => Err(format!(
                "shard `{s}` is not i/n with 0 <= i < n (for example 0/4)"
            )),
        }
    }
}

/// How to run.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// The strategy as named on the command line (recorded).
    pub strategy: String,
    /// States `0..count` (before sharding).
    pub count: u64,
    /// The output folder.
    pub out: PathBuf,
    /// Seed of state 0; the task's `seed_base` when `None`.
    pub seed_base: Option<u64>,
    /// This run's share.
    pub shard: Shard,
    /// Parallel jobs, each with a one-thread simulator.
    pub workers: usize,
    /// The simulator of every job (its thread count is ignored).
    pub simulator: SimulatorConfig,
    /// A states folder of another run from the same inputs: its states
    /// with this run's seeds, strategy, plugin and parameters are copied
    /// rather than made again (none when the folder does not exist yet).
    pub reuse: Option<PathBuf>,
}

/// Why a run could not go on.
#[derive(Debug, Error)]
pub enum RunError {
    /// The output folder or its index could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The source could not be prepared.
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
    /// Zero workers.
    #[error("workers must be at least 1")]
    NoWorkers,
    /// More states than one run may hold.
    #[error("{asked} states asked; a run holds at most {MAX_STATES}: split it into runs or shards")]
    TooManyStates {
        /// The states asked.
        asked: u64,
    },
    /// The plugin's process is gone and none came back under its name.
    #[error("{0}")]
    PluginLost(String),
    /// The output folder holds states made from other inputs.
    #[error(
        "{dir} holds states made from other inputs (the task, its demonstration or the integrator differ): write this run to another folder, or remove that one"
    )]
    OtherInputs {
        /// The output folder.
        dir: PathBuf,
    },
    /// The folder to copy states from cannot be copied from.
    #[error("cannot copy states from {dir}: {why}")]
    Reuse {
        /// The folder.
        dir: PathBuf,
        /// Why.
        why: String,
    },
    /// A folder's `inputs.json` could not be read.
    #[error(transparent)]
    Inputs(#[from] InputsReadError),
}

/// States one run may hold (its index and queue are sized by the count).
pub const MAX_STATES: u64 = 10_000_000;

/// Whether a run of `count` states may be made (at most [`MAX_STATES`]).
pub fn check_count(count: u64) -> Result<(), RunError> {
    if count > MAX_STATES {
        return Err(RunError::TooManyStates { asked: count });
    }
    Ok(())
}

/// What a run did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSummary {
    /// States written by this run.
    pub written: usize,
    /// States found written already.
    pub skipped: usize,
    /// States copied from the [`RunConfig::reuse`] folder.
    pub reused: usize,
    /// Jobs that failed (recorded in the index, retried by a rerun).
    pub failed: usize,
    /// Plugin versions swapped in, as (previous, new).
    pub swaps: Vec<(String, String)>,
    /// New builds that did not load, with why.
    pub refused: Vec<String>,
}

/// What a worker sends back.
enum Report {
    Done {
        index: u64,
        seed: u64,
        plugin: PluginId,
        result: Result<Made, JobError>,
        wall_time_s: f64,
    },
    Swapped(String, String),
    Refused(String),
    Lost(String),
}

/// Runs the perturbation: `source` prepared from the task and
/// demonstration, `plugin` followed; its progress goes to `progress` as
/// the stage named after the strategy.
pub fn run(
    source: &Source,
    plugin: &HotPlugin,
    config: &RunConfig,
    progress: ProgressSink,
) -> Result<RunSummary, RunError> {
    if config.workers == 0 {
        return Err(RunError::NoWorkers);
    }
    check_count(config.count)?;
    let inputs = RunInputs::of(source, &config.simulator);
    if RunInputs::read(&config.out)?.is_some_and(|recorded| recorded != inputs) {
        return Err(RunError::OtherInputs {
            dir: config.out.clone(),
        });
    }
    if let Some(from) = &config.reuse {
        check_reusable(from, &inputs)?;
    }
    let mut index = StateIndex::open(&config.out)?;
    inputs.write(&config.out)?;
    let body = &source.task.body;
    let initial: Vec<f32> = source.initial.iter().flatten().copied().collect();
    write_f32(
        &config.out.join(SOURCE_FILE),
        &[body.len() as u64, 3],
        &initial,
    )?;
    let a = &source.task.spec.augmentation;
    let seed_base = config.seed_base.unwrap_or(a.seed_base);
    let seed_of = |i: u64| seed_base.wrapping_add(i.wrapping_mul(a.seed_stride));
    let owned: Vec<u64> = (0..config.count)
        .filter(|&i| config.shard.owns(i))
        .collect();
    let skipped = owned.iter().filter(|&&i| index.is_done(i)).count();
    let reused = match &config.reuse {
        Some(from) => {
            let id = PluginId::of(&plugin.listed());
            let parameters = recorded_parameters(source, &id.name);
            let made_alike = |i: u64, entry: &Entry| {
                entry.seed == seed_of(i)
                    && entry.strategy == config.strategy
                    && entry.plugin == id
                    && entry.parameters == parameters
            };
            let copied = copy_states(from, &made_alike, &owned, &mut index)?;
            if copied > 0 {
                progress(Progress::note(format!(
                    "{copied} states copied from {}",
                    from.display()
                )));
            }
            copied
        }
        None => 0,
    };
    let todo: Vec<u64> = owned
        .iter()
        .copied()
        .filter(|&i| !index.is_done(i))
        .collect();
    let mut summary = RunSummary {
        skipped,
        reused,
        ..RunSummary::default()
    };
    let stage = || config.strategy.clone();
    progress(Progress::Started {
        stage: stage(),
        unit: "states",
        total: todo.len() as u64,
    });
    // No more workers than states to make.
    let workers = config.workers.min(todo.len());
    let queue = Mutex::new(todo.into_iter());
    let bounds = Bounds::default();
    let sim_config = SimulatorConfig {
        threads: 1,
        ..config.simulator
    };
    let simulators = Simulator::for_workers(sim_config, workers)?;
    let (sender, receiver) = mpsc::channel::<Report>();
    let lost = AtomicBool::new(false);
    let mut lost_why = None;
    std::thread::scope(|scope| -> Result<(), RunError> {
        let mut handles = Vec::new();
        for mut simulator in simulators {
            let sender = sender.clone();
            let (queue, lost) = (&queue, &lost);
            handles.push(scope.spawn(move || {
                while !lost.load(Ordering::Relaxed) {
                    let next = queue.lock().map(|mut q| q.next()).unwrap_or(None);
                    let Some(i) = next else { break };
                    progress(Progress::Begun {
                        stage: stage(),
                        item: i,
                    });
                    let (current, refresh) = plugin.for_next_job();
                    match refresh {
                        Refresh::Lost(why) => {
                            lost.store(true, Ordering::Relaxed);
                            let _ = sender.send(Report::Lost(why));
                            break;
                        }
                        Refresh::Unchanged => {}
                        Refresh::Swapped { previous } => {
                            let _ = sender
                                .send(Report::Swapped(previous, current.version().to_string()));
                        }
                        Refresh::Kept(e) => {
                            let _ = sender.send(Report::Refused(e.to_string()));
                        }
                    }
                    let params = source.task.spec.strategy_params(current.name());
                    let started = Instant::now();
                    let result = source.make(&current, &params, i, seed_of(i), &mut simulator);
                    let report = Report::Done {
                        index: i,
                        seed: seed_of(i),
                        plugin: PluginId::of(&current),
                        result,
                        wall_time_s: started.elapsed().as_secs_f64(),
                    };
                    if sender.send(report).is_err() {
                        break;
                    }
                }
            }));
        }
        drop(sender);
        for report in receiver {
            match report {
                Report::Swapped(from, to) => {
                    progress(Progress::note(swapped_note(&from, &to)));
                    summary.swaps.push((from, to));
                }
                Report::Lost(why) => {
                    lost_why.get_or_insert(why);
                }
                Report::Refused(why) => {
                    progress(Progress::note(kept_note(&why)));
                    summary.refused.push(why);
                }
                Report::Done {
                    index: i,
                    seed,
                    plugin: id,
                    result,
                    wall_time_s,
                } => {
                    let parameters = recorded_parameters(source, &id.name);
                    let mut entry = Entry {
                        index: i,
                        seed,
                        strategy: config.strategy.clone(),
                        plugin: id,
                        parameters,
                        file: None,
                        plausibility: None,
                        plausible: None,
                        answer: None,
                        frames: 0,
                        dropped_steps: 0,
                        wall_time_s,
                        error: None,
                    };
                    match result {
                        Ok(made) => {
                            let file = state_file(i);
                            let flat: Vec<f32> = made.positions.iter().flatten().copied().collect();
                            write_f32(
                                &config.out.join(&file),
                                &[made.positions.len() as u64, 3],
                                &flat,
                            )?;
                            entry.plausible =
                                Some(made.plausibility.within(&bounds, made.positions.len()));
                            entry.file = Some(file);
                            entry.plausibility = Some(made.plausibility);
                            entry.answer = Some(made.answer.to_string());
                            entry.frames = made.frames;
                            entry.dropped_steps = made.dropped_steps;
                            summary.written += 1;
                        }
                        Err(e) => {
                            progress(Progress::note(format!("state {i} failed: {e}")));
                            entry.error = Some(e.to_string());
                            summary.failed += 1;
                        }
                    }
                    index.append(entry)?;
                    progress(Progress::Advanced { stage: stage() });
                }
            }
        }
        for handle in handles {
            handle.join().expect("a worker panicked outside the plugin");
        }
        Ok(())
    })?;
    progress(Progress::Finished { stage: stage() });
    match lost_why {
        Some(why) => Err(RunError::PluginLost(why)),
        None => Ok(summary),
    }
}

/// The parameters a state's index line records for plugin `name`.
fn recorded_parameters(source: &Source, name: &str) -> serde_json::Value {
    serde_json::from_str(&source.task.spec.strategy_params(name)).unwrap_or_default()
}

/// Refuses `from` as a folder to copy states from unless it holds a
/// state index and was made from `inputs`; checked before anything is
/// written.
fn check_reusable(from: &Path, inputs: &RunInputs) -> Result<(), RunError> {
    let refuse = |why: String| RunError::Reuse {
        dir: from.to_path_buf(),
        why,
    };
    if !from.join(INDEX_FILE).is_file() {
        return Err(refuse(format!("it holds no {INDEX_FILE}")));
    }
    match RunInputs::read(from)? {
        None => Err(refuse("it records no inputs.json (a run older than the file), so whether its states fit this run is unknown".into())),
        Some(theirs) if &theirs != inputs => Err(refuse(format!(
            "its states were made from other inputs ({} on {}; this run: {} on {}, or the task file or demonstration differ)",
            theirs.task, theirs.integrator, inputs.task, inputs.integrator
        ))),
        Some(_) => Ok(()),
    }
}

/// Copies into `index`'s folder the states of `from` among `owned` that
/// are not written yet and whose line `made_alike` accepts; how many.
/// `from` has passed [`check_reusable`].
fn copy_states(
    from: &Path,
    made_alike: &dyn Fn(u64, &Entry) -> bool,
    owned: &[u64],
    index: &mut StateIndex,
) -> Result<usize, RunError> {
    let refuse = |why: String| RunError::Reuse {
        dir: from.to_path_buf(),
        why,
    };
    let theirs = read_written(from).map_err(|e| refuse(e.to_string()))?;
    let copies: Vec<(u64, &Entry)> = owned
        .iter()
        .filter(|&&i| !index.is_done(i))
        .filter_map(|&i| theirs.get(&i).map(|entry| (i, entry)))
        .filter(|&(i, entry)| made_alike(i, entry))
        .collect();
    for &(i, entry) in &copies {
        let file = entry.file.as_deref().unwrap_or_default();
        let bytes = std::fs::read(from.join(file)).map_err(|e| refuse(format!("{file}: {e}")))?;
        let mine = state_file(i);
        write_atomically(&index.folder().join(&mine), |w| {
            std::io::Write::write_all(w, &bytes)
        })?;
        index.append(Entry {
            file: Some(mine),
            ..entry.clone()
        })?;
    }
    Ok(copies.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_indices_and_bad_ones_are_refused() {
        let shard: Shard = "1/3".parse().unwrap();
        assert_eq!(
            (0..9).filter(|&i| shard.owns(i)).collect::<Vec<_>>(),
            [1, 4, 7]
        );
        assert!(Shard::ALL.owns(5));
        for bad in ["3/3", "1", "a/b", "-1/2"] {
            let err = bad.parse::<Shard>().unwrap_err();
            assert!(err.contains(bad) && err.contains("i/n"), "{err}");
        }
    }
}
