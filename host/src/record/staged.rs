//! A staged episode: one state's replay kept on disk until datasets are
//! assembled from it. It lives in `episodes/state_NNNNNN/`: `episode.json`
//! (the verdict, timings and image statistics), and for a success
//! `states.npy` and `actions.npy` (T x 8), `environment_state.npy` (T x 3K,
//! the object keypoints' positions), with cameras `front.h264s` and
//! `wrist.h264s` (the frames' H.264 samples) and, when asked for,
//! `episode.mcap`. It is
//! written in a `.partial` folder and renamed into place, so an episode is
//! there whole or not at all.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::stats::FeatureStats;
use super::video::{Sample, VideoError, read_samples, write_samples};
use crate::io::atomic::{WriteError, write_json};
use crate::io::npy::write_f32;
use crate::render::RendererKind;

/// The staged episodes' folder inside a run folder.
pub const EPISODES_DIR: &str = "episodes";
const META: &str = "episode.json";
/// The keypoints' positions in a staged episode.
const ENVIRONMENT_FILE: &str = "environment_state.npy";
/// The recording's file name in a staged episode.
pub const MCAP_FILE: &str = "episode.mcap";

/// Why a staged episode could not be written or read.
#[derive(Debug, Error)]
pub enum StageError {
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A folder could not be made, renamed or listed.
    #[error("{path}: {source}")]
    Io {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A staged file is damaged.
    #[error("{path}: {problem}")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// A sample file could not be read.
    #[error(transparent)]
    Video(#[from] VideoError),
}

/// Wall time of each part of an episode's making (seconds).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimes {
    /// Simulation.
    pub physics_s: f64,
    /// Rendering.
    pub render_s: f64,
    /// H.264 encoding.
    pub encode_s: f64,
    /// Writing files.
    pub write_s: f64,
}

impl std::ops::AddAssign for StageTimes {
    fn add_assign(&mut self, o: Self) {
        self.physics_s += o.physics_s;
        self.render_s += o.render_s;
        self.encode_s += o.encode_s;
        self.write_s += o.write_s;
    }
}

/// What `episode.json` says.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMeta {
    /// The state the episode starts from.
    pub state: u64,
    /// Whether the task's criterion passed.
    pub success: bool,
    /// The criterion's figures, or why the episode could not be made.
    pub outcome: serde_json::Value,
    /// Frames recorded.
    pub length: usize,
    /// Frames per second.
    pub fps: u32,
    /// Image size (width, height).
    pub size: (usize, usize),
    /// The time each part took.
    pub times: StageTimes,
    /// Image statistics per camera key (`front`, `wrist`), for a success.
    pub image_stats: BTreeMap<String, FeatureStats>,
    /// Whether `episode.mcap` is there.
    pub mcap: bool,
    /// Whether the cameras were rendered (their sample files are there).
    #[serde(default = "rendered")]
    pub cameras: bool,
    /// The object keypoints (particle indices, object order) whose positions
    /// `environment_state.npy` holds; empty for an episode staged before them.
    #[serde(default)]
    pub keypoints: Vec<u32>,
    /// How the images were drawn, when there are cameras (episodes staged
    /// before the choice were flat-shaded).
    #[serde(default)]
    pub renderer: RendererKind,
}

/// Episodes staged before `cameras` was recorded all had both cameras.
fn rendered() -> bool {
    true
}

/// A recorded episode's frames.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeFrames {
    /// The observed 8-D state of every frame.
    pub states: Vec<[f32; 8]>,
    /// The 8-D action of every frame.
    pub actions: Vec<[f32; 8]>,
    /// The keypoints' positions of every frame, row after row (T x 3K).
    pub environment: Vec<f32>,
    /// The front camera's samples (none without cameras).
    pub front: Vec<Sample>,
    /// The wrist camera's samples (none without cameras).
    pub wrist: Vec<Sample>,
}

/// The staged folder of state `state`.
pub fn staged_dir(run: &Path, state: u64) -> PathBuf {
    run.join(EPISODES_DIR).join(format!("state_{state:06}"))
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StageError + '_ {
    move |source| StageError::Io {
        path: path.into(),
        source,
    }
}

/// Removes half-written staged episodes left by a killed run.
pub fn remove_partial(run: &Path) -> Result<(), StageError> {
    let dir = run.join(EPISODES_DIR);
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(());
    };
    for entry in entries.flatten() {
        if entry.file_name().to_string_lossy().ends_with(".partial") {
            std::fs::remove_dir_all(entry.path()).map_err(io(&entry.path()))?;
        }
    }
    Ok(())
}

/// The states whose episodes are staged in `run`, with what each says, in state order.
pub fn read_staged(run: &Path) -> Result<BTreeMap<u64, EpisodeMeta>, StageError> {
    let dir = run.join(EPISODES_DIR);
    let mut out = BTreeMap::new();
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return Ok(out);
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        let Some(state) = name
            .strip_prefix("state_")
            .and_then(|n| n.parse::<u64>().ok())
        else {
            continue;
        };
        let path = entry.path().join(META);
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let meta: EpisodeMeta = serde_json::from_str(&text).map_err(|e| StageError::Damaged {
            path: path.clone(),
            problem: e.to_string(),
        })?;
        out.insert(state, meta);
    }
    Ok(out)
}

/// Stages an episode: `meta`, and `frames` for a success; `mcap` (a finished
/// recording in the partial folder) is kept.
pub fn stage(
    run: &Path,
    meta: &EpisodeMeta,
    frames: Option<&EpisodeFrames>,
) -> Result<(), StageError> {
    let done = staged_dir(run, meta.state);
    let partial = partial_dir(run, meta.state);
    if let Some(frames) = frames {
        let rows = |v: &[[f32; 8]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let t = frames.states.len() as u64;
        write_f32(&partial.join("states.npy"), &[t, 8], &rows(&frames.states))?;
        write_f32(
            &partial.join("actions.npy"),
            &[t, 8],
            &rows(&frames.actions),
        )?;
        if !meta.keypoints.is_empty() {
            let dim = 3 * meta.keypoints.len() as u64;
            write_f32(
                &partial.join(ENVIRONMENT_FILE),
                &[t, dim],
                &frames.environment,
            )?;
        }
        if meta.cameras {
            for (name, samples) in [
                ("front.h264s", &frames.front),
                ("wrist.h264s", &frames.wrist),
            ] {
                crate::io::atomic::write_atomically(&partial.join(name), |w| {
                    write_samples(w, samples)
                })?;
            }
        }
    }
    write_json(&partial.join(META), meta)?;
    if done.exists() {
        std::fs::remove_dir_all(&done).map_err(io(&done))?;
    }
    std::fs::rename(&partial, &done).map_err(io(&done))?;
    Ok(())
}

/// The folder an episode is written in before it is staged (made empty).
pub fn partial_dir(run: &Path, state: u64) -> PathBuf {
    run.join(EPISODES_DIR)
        .join(format!(".state_{state:06}.partial"))
}

/// Makes the empty partial folder of `state`.
pub fn start_partial(run: &Path, state: u64) -> Result<PathBuf, StageError> {
    let partial = partial_dir(run, state);
    if partial.exists() {
        std::fs::remove_dir_all(&partial).map_err(io(&partial))?;
    }
    std::fs::create_dir_all(&partial).map_err(io(&partial))?;
    Ok(partial)
}

/// Reads the frames of the staged episode `meta` describes.
pub fn read_frames(run: &Path, meta: &EpisodeMeta) -> Result<EpisodeFrames, StageError> {
    let dir = staged_dir(run, meta.state);
    let damaged = |path: &Path, problem: String| StageError::Damaged {
        path: path.into(),
        problem,
    };
    let table = |name: &str| -> Result<Vec<[f32; 8]>, StageError> {
        let path = dir.join(name);
        crate::sim::particle_file::read_trajectory(&path).map_err(|e| damaged(&path, e.to_string()))
    };
    let states = table("states.npy")?;
    let path = dir.join(ENVIRONMENT_FILE);
    let dim = 3 * meta.keypoints.len();
    let environment = match dim {
        0 => Vec::new(),
        _ => crate::io::npy::read_f32(&path, &[states.len(), dim])
            .map_err(|problem| damaged(&path, problem))?,
    };
    let samples = |name: &str| match meta.cameras {
        true => read_samples(&dir.join(name)),
        false => Ok(Vec::new()),
    };
    Ok(EpisodeFrames {
        actions: table("actions.npy")?,
        environment,
        front: samples("front.h264s")?,
        wrist: samples("wrist.h264s")?,
        states,
    })
}
