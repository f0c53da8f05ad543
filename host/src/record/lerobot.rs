//! What LeRobot's v3.0 and v2.1 datasets share: the features, the frame
//! table (state, action, the object keypoints as `observation.environment_state`,
//! timestamp, indices) with its statistics, and the episodes a dataset is made from.

use crate::names::Named;
use crate::render::RendererKind;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::staged::{EpisodeFrames, EpisodeMeta, StageError};
use super::stats::FeatureStats;
use super::table::Table;
use super::video::VideoError;
use crate::io::atomic::{WriteError, write_json};

/// Names of the 8 state and action dimensions.
pub const VECTOR_NAMES: [&str; 8] = ["x", "y", "z", "qw", "qx", "qy", "qz", "gripper"];
/// The camera keys of a staged episode and their dataset feature names.
pub const CAMERAS: [(&str, &str); 2] = [
    ("front", "observation.images.front"),
    ("wrist", "observation.images.wrist"),
];
/// The feature of the object keypoints' positions (LeRobot's name for privileged state).
pub const ENVIRONMENT_KEY: &str = "observation.environment_state";
/// The robot, as info.json names it.
pub const ROBOT_TYPE: &str = "xarm7";
/// Episodes per chunk folder.
pub const CHUNKS_SIZE: usize = 1000;
/// The scalar frame columns, with their dtypes.
const SCALARS: [(&str, &str); 5] = [
    ("timestamp", "float32"),
    ("frame_index", "int64"),
    ("episode_index", "int64"),
    ("index", "int64"),
    ("task_index", "int64"),
];

/// Why a dataset could not be written.
#[derive(Debug, Error)]
pub enum DatasetError {
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A staged episode could not be read.
    #[error(transparent)]
    Stage(#[from] StageError),
    /// A video could not be written.
    #[error(transparent)]
    Video(#[from] VideoError),
    /// A folder could not be made or replaced.
    #[error("{path}: {source}")]
    Io {
        /// The folder.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Episodes of different sizes or rates in one dataset.
    #[error("episode of state {state} is {what}, unlike the first episode of the dataset")]
    Mismatch {
        /// The state.
        state: u64,
        /// What differs.
        what: String,
    },
}

/// One episode of a dataset: where it is staged and what it says.
#[derive(Clone, Debug)]
pub struct DatasetEpisode {
    /// The run folder it is staged in.
    pub run: PathBuf,
    /// Its staged description.
    pub meta: EpisodeMeta,
}

/// What a dataset is about.
#[derive(Clone, Debug)]
pub struct DatasetInfo {
    /// The task's instruction (the one task of the dataset).
    pub task: String,
    /// Frames per second.
    pub fps: u32,
    /// Image size (width, height).
    pub size: (usize, usize),
    /// Whether the episodes have camera videos.
    pub cameras: bool,
    /// The object keypoints' particle indices (none: no environment state).
    pub keypoints: Vec<u32>,
    /// How the images were drawn, when there are cameras.
    pub renderer: Option<RendererKind>,
}

impl DatasetInfo {
    /// The common settings of `episodes` (the first's), checked on all.
    pub fn of(task: &str, episodes: &[DatasetEpisode]) -> Result<Option<Self>, DatasetError> {
        let Some(first) = episodes.first() else {
            return Ok(None);
        };
        let settings = |m: &EpisodeMeta| {
            let renderer = m.cameras.then_some(m.renderer);
            (m.fps, m.size, m.cameras, m.keypoints.clone(), renderer)
        };
        for e in episodes {
            if settings(&e.meta) != settings(&first.meta) {
                let cameras = match e.meta.cameras {
                    true => format!("with {} cameras", e.meta.renderer.name()),
                    false => "without cameras".into(),
                };
                return Err(DatasetError::Mismatch {
                    state: e.meta.state,
                    what: format!(
                        "{:?} pixels at {} fps {cameras}, keypoints {:?}",
                        e.meta.size, e.meta.fps, e.meta.keypoints
                    ),
                });
            }
        }
        Ok(Some(Self {
            task: task.into(),
            fps: first.meta.fps,
            size: first.meta.size,
            cameras: first.meta.cameras,
            keypoints: first.meta.keypoints.clone(),
            renderer: first.meta.cameras.then_some(first.meta.renderer),
        }))
    }

    /// The camera keys (staged, dataset) the episodes have.
    pub fn cameras(&self) -> &'static [(&'static str, &'static str)] {
        if self.cameras { &CAMERAS } else { &[] }
    }

    /// Components of `observation.environment_state`: 3 per keypoint.
    pub fn environment_dim(&self) -> usize {
        3 * self.keypoints.len()
    }
}

/// `features` of info.json.
pub fn features(info: &DatasetInfo) -> serde_json::Value {
    let (w, h) = info.size;
    let mut map = serde_json::Map::new();
    for key in ["observation.state", "action"] {
        map.insert(
            key.into(),
            serde_json::json!({"dtype": "float32", "shape": [8], "names": VECTOR_NAMES, "fps": info.fps}),
        );
    }
    if !info.keypoints.is_empty() {
        let names = crate::task::keypoints::feature_names(&info.keypoints);
        map.insert(
            ENVIRONMENT_KEY.into(),
            serde_json::json!({"dtype": "float32", "shape": [info.environment_dim()], "names": names, "fps": info.fps}),
        );
    }
    for (_, key) in info.cameras() {
        map.insert(
            (*key).into(),
            serde_json::json!({
                "dtype": "video",
                "shape": [h, w, 3],
                "names": ["height", "width", "channels"],
                "info": {
                    "video.height": h,
                    "video.width": w,
                    "video.codec": "h264",
                    "video.pix_fmt": "yuv420p",
                    "video.is_depth_map": false,
                    "video.fps": info.fps,
                    "video.channels": 3,
                    "has_audio": false,
                    "video.renderer": info.renderer.map(|r| r.name()),
                },
            }),
        );
    }
    for (key, dtype) in SCALARS {
        map.insert(
            key.into(),
            serde_json::json!({"dtype": dtype, "shape": [1], "names": null, "fps": info.fps}),
        );
    }
    serde_json::Value::Object(map)
}

/// Every frame of a dataset, column by column.
#[derive(Clone, Debug, Default)]
pub struct FrameTable {
    /// `observation.state`.
    pub states: Vec<[f32; 8]>,
    /// `action`.
    pub actions: Vec<[f32; 8]>,
    /// `observation.environment_state`, row after row.
    pub environment: Vec<f32>,
    /// Its components per row (0: not in the dataset).
    pub environment_dim: usize,
    /// `frame_index`.
    pub frame_index: Vec<i64>,
    /// `episode_index`.
    pub episode_index: Vec<i64>,
    fps: u32,
}

impl FrameTable {
    /// An empty table of the frames of a dataset `info` describes.
    pub fn new(info: &DatasetInfo) -> Self {
        Self {
            fps: info.fps,
            environment_dim: info.environment_dim(),
            ..Self::default()
        }
    }

    /// Appends episode `episode`'s frames and returns its rows.
    pub fn push(&mut self, episode: usize, frames: &EpisodeFrames) -> Range<usize> {
        let from = self.states.len();
        self.states.extend_from_slice(&frames.states);
        self.actions.extend_from_slice(&frames.actions);
        self.environment.extend_from_slice(&frames.environment);
        let length = frames.states.len();
        self.frame_index.extend(0..length as i64);
        self.episode_index
            .extend(std::iter::repeat_n(episode as i64, length));
        from..self.states.len()
    }

    /// Rows in all.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }

    /// The environment state of `rows`, row after row.
    fn environment_rows(&self, rows: Range<usize>) -> &[f32] {
        let d = self.environment_dim;
        &self.environment[rows.start * d..rows.end * d]
    }

    /// `timestamp` of row `i`: exactly frame_index / fps in float32.
    fn timestamp(&self, i: usize) -> f32 {
        (self.frame_index[i] as f64 / self.fps as f64) as f32
    }

    /// The scalar columns of `rows` as float64, by name.
    fn scalar(&self, name: &str, rows: Range<usize>) -> Vec<f64> {
        rows.map(|i| match name {
            "timestamp" => self.timestamp(i) as f64,
            "frame_index" => self.frame_index[i] as f64,
            "episode_index" => self.episode_index[i] as f64,
            "index" => i as f64,
            // One task per dataset: task_index is 0 on every row.
            _ => 0.0,
        })
        .collect()
    }

    /// The statistics of every non-image feature over `rows`.
    pub fn stats(&self, rows: Range<usize>) -> BTreeMap<String, FeatureStats> {
        let mut out = BTreeMap::new();
        out.insert(
            "observation.state".into(),
            FeatureStats::of_rows(&self.states[rows.clone()]),
        );
        out.insert(
            "action".into(),
            FeatureStats::of_rows(&self.actions[rows.clone()]),
        );
        if self.environment_dim > 0 {
            out.insert(
                ENVIRONMENT_KEY.into(),
                FeatureStats::of_flat_rows(
                    self.environment_rows(rows.clone()),
                    self.environment_dim,
                ),
            );
        }
        for (name, _) in SCALARS {
            out.insert(
                name.into(),
                FeatureStats::of_columns(vec![self.scalar(name, rows.clone())]),
            );
        }
        out
    }

    /// Writes `rows` as a frame parquet file.
    pub fn write(&self, rows: Range<usize>, path: &Path) -> Result<(), WriteError> {
        let mut table = Table::new();
        table.float32_rows("observation.state", &self.states[rows.clone()]);
        table.float32_rows("action", &self.actions[rows.clone()]);
        if self.environment_dim > 0 {
            table.float32_flat_rows(
                ENVIRONMENT_KEY,
                self.environment_rows(rows.clone()),
                self.environment_dim,
            );
        }
        table.float32(
            "timestamp",
            rows.clone().map(|i| self.timestamp(i)).collect(),
        );
        table.int64("frame_index", self.frame_index[rows.clone()].to_vec());
        table.int64("episode_index", self.episode_index[rows.clone()].to_vec());
        table.int64("index", rows.clone().map(|i| i as i64).collect());
        table.int64("task_index", vec![0; rows.len()]);
        table.write(path)
    }
}

/// The statistics of every feature of a dataset: the frames' exactly, the
/// images' aggregated over the episodes.
pub fn dataset_stats(
    frames: &FrameTable,
    episodes: &[DatasetEpisode],
) -> BTreeMap<String, serde_json::Value> {
    let mut out: BTreeMap<String, serde_json::Value> = frames
        .stats(0..frames.len())
        .into_iter()
        .map(|(k, v)| (k, v.to_json(false)))
        .collect();
    for (camera, key) in CAMERAS {
        let parts: Vec<&FeatureStats> = episodes
            .iter()
            .filter_map(|e| e.meta.image_stats.get(camera))
            .collect();
        if let Some(stats) = FeatureStats::aggregate(&parts) {
            out.insert(key.into(), stats.to_json(true));
        }
    }
    out
}

/// Writes the dataset's `meta/stats.json` and `meta/info.json`: the keys
/// both versions share, and `extra` (the version and its own keys).
pub fn write_info(
    root: &Path,
    info: &DatasetInfo,
    frames: &FrameTable,
    episodes: &[DatasetEpisode],
    extra: serde_json::Value,
) -> Result<(), DatasetError> {
    write_json(
        &root.join("meta/stats.json"),
        &dataset_stats(frames, episodes),
    )?;
    let mut json = serde_json::json!({
        "robot_type": ROBOT_TYPE,
        "keypoint_indices": info.keypoints,
        "total_episodes": episodes.len(),
        "total_frames": frames.len(),
        "total_tasks": 1,
        "chunks_size": CHUNKS_SIZE,
        "fps": info.fps,
        "splits": {"train": format!("0:{}", episodes.len())},
        "features": features(info),
    });
    if let (Some(map), serde_json::Value::Object(extra)) = (json.as_object_mut(), extra) {
        map.extend(extra);
    }
    Ok(write_json(&root.join("meta/info.json"), &json)?)
}

/// Removes `dir` if it exists and makes it again, empty.
pub fn fresh_dir(dir: &Path) -> Result<(), DatasetError> {
    let io = |source| DatasetError::Io {
        path: dir.into(),
        source,
    };
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(io)?;
    }
    std::fs::create_dir_all(dir).map_err(io)
}

/// Makes the folder holding `path`.
pub fn parent_dir(path: &Path) -> Result<(), DatasetError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|source| DatasetError::Io {
        path: dir.into(),
        source,
    })
}
