//! Synthesis over a perturbation folder: a trajectory for every written
//! state, `traj_NNNNNN.npy` (T x 8) with its line in `index.jsonl` (the
//! phases, the plugin, and the files used).

use super::preset::Preset;
use super::progress::{Progress, ProgressSink};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::state_index::{PluginId, SOURCE_FILE, read_written};
use super::synthesis::{Method, Phases, SynthesisError, synthesise};
use crate::io::atomic::{WriteError, write_json_lines};
use crate::io::npy::write_f32;
use crate::plugin::Plugin;
use crate::plugin::hot_swap::{HotPlugin, Refresh, kept_note, swapped_note};
use crate::sim::particle_file::{ParticleFileError, read_particle_arrays};
use crate::task::spec::Warping;

/// Why the synthesis of a folder stopped.
#[derive(Debug, Error)]
pub enum WarpRunError {
    /// The folder has no readable index.
    #[error("cannot read {path}: {source} (is it a `deformgen perturb` folder?)")]
    Index {
        /// The index file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A state file could not be read.
    #[error(transparent)]
    State(#[from] ParticleFileError),
    /// A trajectory could not be synthesised.
    #[error("state {state}: {source}")]
    Synthesis {
        /// The state.
        state: u64,
        /// Why.
        source: SynthesisError,
    },
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The warp plugin's process is gone and none came back under its name.
    #[error("{0}")]
    PluginLost(String),
    /// A state could not be settled before warping.
    #[error("state {state}: cannot settle it before warping: {message}")]
    Settle {
        /// The state.
        state: u64,
        /// Why.
        message: String,
    },
}

/// One line of a synthesis folder's `index.jsonl`: a trajectory written,
/// or why the warp of that state failed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryEntry {
    /// The state.
    pub state: u64,
    /// The trajectory file, in the folder, when the warp succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The method as asked for.
    pub method: String,
    /// The synthesis preset.
    pub preset: Preset,
    /// Where each phase begins, when the warp succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phases: Option<Phases>,
    /// The plugin that warped.
    pub plugin: PluginId,
    /// The source state file.
    pub source_state: String,
    /// The target state file.
    pub target_state: String,
    /// Whether the target was settled in the scene before warping.
    #[serde(default)]
    pub settled: bool,
    /// The demonstration file.
    pub demo: String,
    /// Why the warp failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The readable lines of `dir/index.jsonl`, in order. Reads only.
pub fn read_lines(dir: &Path) -> std::io::Result<Vec<TrajectoryEntry>> {
    let text = std::fs::read_to_string(dir.join(INDEX_FILE))?;
    Ok(text
        .lines()
        .filter_map(|line| serde_json::from_str(line).ok())
        .collect())
}

/// The entries of `dir/index.jsonl` whose trajectory was written, by state
/// (failed and unreadable lines left out). Reads only.
pub fn read_warped(dir: &Path) -> std::io::Result<BTreeMap<u64, TrajectoryEntry>> {
    Ok(read_lines(dir)?
        .into_iter()
        .filter(|e| e.error.is_none() && e.file.as_ref().is_some_and(|f| dir.join(f).is_file()))
        .map(|e| (e.state, e))
        .collect())
}

/// The index file of a synthesis folder.
const INDEX_FILE: &str = "index.jsonl";

/// The demonstration and how to warp it.
pub struct WarpJob<'a> {
    /// The warp plugin, followed state by state (a rebuilt library or a
    /// process that took the name over warps the next state).
    pub plugin: &'a HotPlugin,
    /// The method (plugin name and preset).
    pub method: &'a Method,
    /// The method as asked for (recorded).
    pub label: &'a str,
    /// The task's synthesis settings.
    pub warping: &'a Warping,
    /// The demonstration's commands.
    pub demo: &'a [[f32; 8]],
    /// The demonstration's file (recorded).
    pub demo_file: &'a Path,
    /// Turns each saved state into the one the episode starts from (settled
    /// in the scene), so the warp targets where the object will be; the
    /// saved state itself when `None`.
    pub settle: Option<&'a SettleFn<'a>>,
    /// States settled at once, each on its own thread (the warps
    /// themselves run one after another, in state order).
    pub workers: usize,
    /// Keep the trajectories already in the folder that this job would
    /// make again: the same state, plugin version, method, preset,
    /// settling, source, target and demonstration files. Only for a folder
    /// whose task and method cannot have changed since (`generate`'s).
    pub keep_written: bool,
}

/// A state (object order) to the state the episode starts from, or why
/// not; called from several threads at once.
pub type SettleFn<'a> = dyn Fn(&[[f32; 3]]) -> Result<Vec<[f32; 3]>, String> + Sync + 'a;

/// The trajectory file of state `i`.
pub fn trajectory_file(state: u64) -> String {
    format!("traj_{state:06}.npy")
}

/// `path` made absolute (as given when that fails), for the index.
fn absolute(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

/// The progress stage of synthesis.
pub const WARP_STAGE: &str = "warp";

/// Synthesises a trajectory for every written state of `states` into `out`,
/// telling `progress` of each (stage [`WARP_STAGE`]). A state whose warp
/// fails (the plugin refused, died, hung or answered what is not a pose)
/// gets a line with the reason and the others go on; the stage stops when
/// the plugin's process is gone for good or the settings cannot work. The
/// index is written with every line made, also when the stage stops.
pub fn warp_states(
    job: &WarpJob,
    states: &Path,
    out: &Path,
    progress: ProgressSink,
) -> Result<Vec<TrajectoryEntry>, WarpRunError> {
    let source_file = states.join(SOURCE_FILE);
    let source: Vec<[f32; 3]> = read_particle_arrays(&source_file)?;
    let entries = read_written(states).map_err(|source| WarpRunError::Index {
        path: states.join("index.jsonl"),
        source,
    })?;
    std::fs::create_dir_all(out).map_err(|source| WriteError::Io {
        path: out.into(),
        source,
    })?;
    let stage = || WARP_STAGE.to_string();
    progress(Progress::Started {
        stage: stage(),
        unit: "trajectories",
        total: entries.len() as u64,
    });
    let mut lines = Vec::new();
    let kept = if job.keep_written {
        read_warped(out).unwrap_or_default()
    } else {
        BTreeMap::new()
    };
    let plugin = job.plugin.listed();
    let mut targets: Vec<(u64, PathBuf)> = Vec::new();
    for (&state, entry) in &entries {
        let target = states.join(entry.file.as_deref().unwrap_or_default());
        let unmade = unmade_line(job, state, &plugin, &source_file, &target);
        let same = |line: &&TrajectoryEntry| {
            TrajectoryEntry {
                file: None,
                phases: None,
                ..(*line).clone()
            } == unmade
        };
        match kept.get(&state).filter(same) {
            Some(line) => {
                lines.push(line.clone());
                progress(Progress::Advanced { stage: stage() });
            }
            None => targets.push((state, target)),
        }
    }
    let made = targets.chunks(job.workers.max(1)).try_for_each(|chunk| {
        for ((state, target_file), target) in chunk.iter().zip(targets_of(job, chunk)) {
            let line = warp_one(
                job,
                *state,
                (&source_file, &source),
                (target_file, target?),
                out,
                progress,
            )?;
            if let Some(why) = &line.error {
                progress(Progress::note(format!("state {state}: warp failed: {why}")));
            }
            lines.push(line);
            progress(Progress::Advanced { stage: stage() });
        }
        Ok(())
    });
    progress(Progress::Finished { stage: stage() });
    lines.sort_by_key(|line| line.state);
    write_json_lines(&out.join(INDEX_FILE), &lines)?;
    made.map(|()| lines)
}

/// The positions each state of `chunk` (index and saved file) is warped
/// onto: read, and settled when the job settles, one thread per state.
fn targets_of(job: &WarpJob, chunk: &[(u64, PathBuf)]) -> Vec<Result<Vec<[f32; 3]>, WarpRunError>> {
    let target = |&(state, ref file): &(u64, PathBuf)| {
        let saved: Vec<[f32; 3]> = read_particle_arrays(file)?;
        match job.settle {
            Some(settle) => {
                settle(&saved).map_err(|message| WarpRunError::Settle { state, message })
            }
            None => Ok(saved),
        }
    };
    if chunk.len() == 1 || job.settle.is_none() {
        return chunk.iter().map(target).collect();
    }
    std::thread::scope(|scope| {
        let running: Vec<_> = chunk
            .iter()
            .map(|one| scope.spawn(move || target(one)))
            .collect();
        running
            .into_iter()
            .map(|r| {
                r.join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
            .collect()
    })
}

/// The line of state `state` before its warp: what `plugin` warps, from
/// which files, with neither trajectory nor failure yet.
fn unmade_line(
    job: &WarpJob,
    state: u64,
    plugin: &Plugin,
    source_file: &Path,
    target_file: &Path,
) -> TrajectoryEntry {
    TrajectoryEntry {
        state,
        file: None,
        method: job.label.into(),
        preset: job.method.preset,
        phases: None,
        plugin: PluginId::of(plugin),
        source_state: absolute(source_file),
        target_state: absolute(target_file),
        settled: job.settle.is_some(),
        demo: absolute(job.demo_file),
        error: None,
    }
}

/// Warps state `state` onto `target` (settled from its saved positions in
/// `target_file`) and writes its trajectory, or returns the line of its failure.
fn warp_one(
    job: &WarpJob,
    state: u64,
    (source_file, source): (&Path, &[[f32; 3]]),
    (target_file, target): (&Path, Vec<[f32; 3]>),
    out: &Path,
    progress: ProgressSink,
) -> Result<TrajectoryEntry, WarpRunError> {
    progress(Progress::Begun {
        stage: WARP_STAGE.into(),
        item: state,
    });
    let (plugin, refresh) = job.plugin.for_next_job();
    match refresh {
        Refresh::Lost(why) => return Err(WarpRunError::PluginLost(why)),
        Refresh::Unchanged => {}
        Refresh::Swapped { previous } => {
            progress(Progress::note(swapped_note(&previous, plugin.version())))
        }
        Refresh::Kept(e) => progress(Progress::note(kept_note(&e.to_string()))),
    }
    let file = trajectory_file(state);
    let mut line = unmade_line(job, state, &plugin, source_file, target_file);
    match synthesise(&plugin, job.method, job.warping, source, &target, job.demo) {
        Ok(made) => {
            let flat: Vec<f32> = made.commands.iter().flatten().copied().collect();
            write_f32(&out.join(&file), &[made.commands.len() as u64, 8], &flat)?;
            line.file = Some(file);
            line.phases = Some(made.phases);
        }
        Err(e @ (SynthesisError::Plugin(_) | SynthesisError::BadPose(_))) => {
            // A trajectory of an earlier run is no longer this state's.
            let stale = out.join(&file);
            if stale.exists() {
                std::fs::remove_file(&stale).map_err(|source| WriteError::Io {
                    path: stale,
                    source,
                })?;
            }
            line.error = Some(crate::error::chain(&e));
        }
        Err(source) => return Err(WarpRunError::Synthesis { state, source }),
    }
    Ok(line)
}
