//! A LeRobot v3.0 dataset read back for training: every frame's state,
//! object keypoints and action, episode by episode, the mean and standard
//! deviation of each from `meta/stats.json`, and for the image policy both
//! cameras' frames decoded from the dataset's videos and shrunk.

use arrow_array::{Array, FixedSizeListArray, Float32Array, Int64Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::images::{ImageSize, shrink};
use crate::record::lerobot::{CAMERAS, ENVIRONMENT_KEY};

/// The state feature.
pub const STATE_KEY: &str = "observation.state";
/// The action feature.
pub const ACTION_KEY: &str = "action";

/// Why a dataset could not be read for training.
#[derive(Debug, Error)]
pub enum DatasetReadError {
    /// A file of the dataset could not be read.
    #[error("{path}: {cause}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        cause: ReadCause,
    },
    /// The folder is not a LeRobot v3.0 dataset.
    #[error("{path} is not a LeRobot v3.0 dataset: {reason}")]
    NotV3 {
        /// The folder.
        path: PathBuf,
        /// What is missing or different.
        reason: String,
    },
    /// The dataset lacks a feature the policy observes.
    #[error(
        "{path} has no feature `{key}`, which the {policy} policy reads: make the dataset again with this version of `deformgen generate` (with cameras, not `--cameras none`, for the image policy)"
    )]
    MissingFeature {
        /// The dataset.
        path: PathBuf,
        /// The feature.
        key: String,
        /// The policy kind.
        policy: String,
    },
    /// The videos hold another number of frames than the data.
    #[error("{path}: the videos of `{key}` hold {found} frames where the data has {expected}")]
    Frames {
        /// The dataset.
        path: PathBuf,
        /// The camera feature.
        key: String,
        /// Frames decoded.
        found: usize,
        /// Frames in the data files.
        expected: usize,
    },
    /// Datasets given together differ in a feature's size.
    #[error("{path}: `{key}` has {found} components where the first dataset's has {expected}")]
    Mismatch {
        /// The dataset.
        path: PathBuf,
        /// The feature.
        key: String,
        /// Its size here.
        found: usize,
        /// Its size in the first dataset.
        expected: usize,
    },
}

/// Why one file of a dataset could not be read.
#[derive(Debug, Error)]
pub enum ReadCause {
    /// The file could not be opened or read.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// A JSON file is not valid JSON.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// A data file is not valid Parquet.
    #[error(transparent)]
    Parquet(#[from] parquet::errors::ParquetError),
    /// A Parquet batch could not be decoded.
    #[error(transparent)]
    Arrow(#[from] arrow_schema::ArrowError),
    /// A video could not be decoded.
    #[error(transparent)]
    Video(#[from] crate::record::video::VideoError),
    /// `meta/stats.json` lacks a statistic of a feature.
    #[error("no `{key}` {stat}")]
    NoStat {
        /// The feature.
        key: String,
        /// The statistic (`mean`, `std`, `count`).
        stat: &'static str,
    },
    /// A data file's column is missing or of another layout.
    #[error(transparent)]
    Column(#[from] ColumnError),
}

/// What is wrong with a column of a data file.
#[derive(Debug, Error)]
pub enum ColumnError {
    /// The column is absent.
    #[error("no column `{0}`")]
    Missing(String),
    /// The column holds another type.
    #[error("`{name}` is not {expected}")]
    Type {
        /// The column.
        name: String,
        /// The type it should hold.
        expected: &'static str,
    },
    /// A fixed-size list column of another width.
    #[error("`{name}` has {found} components, not {expected}")]
    Width {
        /// The column.
        name: String,
        /// Its width.
        found: usize,
        /// The width expected.
        expected: usize,
    },
}

/// One episode's frames.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrainingEpisode {
    /// The 8-D state of every frame.
    pub states: Vec<[f32; 8]>,
    /// The keypoints of every frame, row after row.
    pub environment: Vec<f32>,
    /// The 8-D action of every frame.
    pub actions: Vec<[f32; 8]>,
    /// Both cameras' images of every frame, channel-first, frame after
    /// frame (empty unless images were asked for).
    pub images: Vec<u8>,
}

impl TrainingEpisode {
    /// Frames.
    pub fn len(&self) -> usize {
        self.states.len()
    }

    /// Whether it has no frames.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty()
    }
}

/// A feature's per-component mean and standard deviation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeanStd {
    /// Means.
    pub mean: Vec<f32>,
    /// Standard deviations (floored, so normalising never divides by zero).
    pub std: Vec<f32>,
}

/// Standard deviations below this count as this (a constant component).
const MIN_STD: f32 = 1e-3;

impl MeanStd {
    /// `values` normalised in place, component `k` of each row of `mean.len()`.
    pub fn normalise(&self, values: &mut [f32]) {
        let d = self.mean.len();
        for (i, v) in values.iter_mut().enumerate() {
            *v = (*v - self.mean[i % d]) / self.std[i % d];
        }
    }

    /// `values` brought back from normalised units in place.
    pub fn denormalise(&self, values: &mut [f32]) {
        let d = self.mean.len();
        for (i, v) in values.iter_mut().enumerate() {
            *v = *v * self.std[i % d] + self.mean[i % d];
        }
    }

    /// The pooled statistics of several datasets' `(mean, std, count)`.
    pub fn pooled(parts: &[(Vec<f64>, Vec<f64>, f64)]) -> Self {
        let dim = parts.first().map_or(0, |p| p.0.len());
        let total: f64 = parts.iter().map(|p| p.2).sum::<f64>().max(1.0);
        let mut mean = vec![0f64; dim];
        let mut square = vec![0f64; dim];
        for (m, s, c) in parts {
            for k in 0..dim {
                mean[k] += c * m[k] / total;
                square[k] += c * (s[k] * s[k] + m[k] * m[k]) / total;
            }
        }
        let std = square
            .iter()
            .zip(&mean)
            .map(|(s, m)| ((s - m * m).max(0.0).sqrt() as f32).max(MIN_STD))
            .collect();
        Self {
            mean: mean.into_iter().map(|m| m as f32).collect(),
            std,
        }
    }
}

/// The normalisation of a policy's inputs and outputs.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Normalisation {
    /// `observation.state`.
    pub state: MeanStd,
    /// `observation.environment_state`.
    pub environment: MeanStd,
    /// `action`.
    pub action: MeanStd,
}

/// Episodes of one or more datasets, with the keypoints' size and the
/// normalisation their `stats.json` files give, pooled.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainingData {
    /// Every episode, the datasets' in the order given.
    pub episodes: Vec<TrainingEpisode>,
    /// Components of the environment state.
    pub environment_dim: usize,
    /// Mean and standard deviation of each feature.
    pub normalisation: Normalisation,
}

/// A feature's `(mean, std, count)` in `stats.json`.
type FeatureMoments = (Vec<f64>, Vec<f64>, f64);

impl TrainingData {
    /// Reads the LeRobot v3.0 datasets `roots` for a policy of kind
    /// `policy`, which needs the state, the keypoints and the action, and
    /// both cameras' images at `images` when given.
    pub fn read(
        roots: &[PathBuf],
        policy: &str,
        images: Option<ImageSize>,
    ) -> Result<Self, DatasetReadError> {
        let mut episodes_all = Vec::new();
        let mut environment_dim = 0;
        let mut moments: [Vec<FeatureMoments>; 3] = Default::default();
        for (k, root) in roots.iter().enumerate() {
            let (mut episodes, dim) = read_dataset(root, policy, images.is_some())?;
            if let Some(size) = images {
                read_images(root, size, &mut episodes)?;
            }
            for (part, key) in moments
                .iter_mut()
                .zip([STATE_KEY, ENVIRONMENT_KEY, ACTION_KEY])
            {
                part.push(read_moments(root, key)?);
            }
            if k > 0 && dim != environment_dim {
                return Err(DatasetReadError::Mismatch {
                    path: root.clone(),
                    key: ENVIRONMENT_KEY.into(),
                    found: dim,
                    expected: environment_dim,
                });
            }
            environment_dim = dim;
            episodes_all.extend(episodes);
        }
        let [state, environment, action] = moments.map(|parts| MeanStd::pooled(&parts));
        Ok(Self {
            episodes: episodes_all,
            environment_dim,
            normalisation: Normalisation {
                state,
                environment,
                action,
            },
        })
    }
}

/// The error of reading `path`, from its cause.
fn read_error<E: Into<ReadCause>>(path: &Path) -> impl Fn(E) -> DatasetReadError + '_ {
    move |cause| DatasetReadError::Read {
        path: path.into(),
        cause: cause.into(),
    }
}

/// The mean, standard deviation and count of feature `key` in the stats.json of `root`.
fn read_moments(root: &Path, key: &str) -> Result<FeatureMoments, DatasetReadError> {
    let path = root.join("meta/stats.json");
    let text = std::fs::read_to_string(&path).map_err(read_error(&path))?;
    let stats: serde_json::Value = serde_json::from_str(&text).map_err(read_error(&path))?;
    let numbers = |stat: &'static str| -> Result<Vec<f64>, DatasetReadError> {
        stats[key][stat]
            .as_array()
            .and_then(|a| a.iter().map(serde_json::Value::as_f64).collect())
            .ok_or_else(|| {
                read_error(&path)(ReadCause::NoStat {
                    key: key.into(),
                    stat,
                })
            })
    };
    let count = numbers("count")?.first().copied().unwrap_or(0.0);
    Ok((numbers("mean")?, numbers("std")?, count))
}

/// The episodes of one dataset and its environment state's size.
fn read_dataset(
    root: &Path,
    policy: &str,
    images: bool,
) -> Result<(Vec<TrainingEpisode>, usize), DatasetReadError> {
    let info_path = root.join("meta/info.json");
    let text = std::fs::read_to_string(&info_path).map_err(|e| DatasetReadError::NotV3 {
        path: root.into(),
        reason: format!("no meta/info.json ({e})"),
    })?;
    let info: serde_json::Value = serde_json::from_str(&text).map_err(read_error(&info_path))?;
    if info["codebase_version"] != "v3.0" {
        return Err(DatasetReadError::NotV3 {
            path: root.into(),
            reason: format!("codebase_version is {}", info["codebase_version"]),
        });
    }
    let cameras = CAMERAS.iter().map(|(_, key)| *key).filter(|_| images);
    for key in [STATE_KEY, ACTION_KEY, ENVIRONMENT_KEY]
        .into_iter()
        .chain(cameras)
    {
        if info["features"].get(key).is_none() {
            return Err(DatasetReadError::MissingFeature {
                path: root.into(),
                key: key.into(),
                policy: policy.into(),
            });
        }
    }
    let mut files = files_under(root, Path::new("data"), "parquet")?;
    files.sort();
    if files.is_empty() {
        return Err(DatasetReadError::NotV3 {
            path: root.into(),
            reason: "no data/chunk-*/file-*.parquet".into(),
        });
    }
    let mut episodes: Vec<TrainingEpisode> = Vec::new();
    let mut dim = 0;
    let mut last_episode = None;
    for file in &files {
        for batch in read_batches(file)? {
            let fail = read_error::<ColumnError>(file);
            let states = fixed_rows(&batch, STATE_KEY, 8).map_err(&fail)?;
            let actions = fixed_rows(&batch, ACTION_KEY, 8).map_err(&fail)?;
            let environment = fixed_rows(&batch, ENVIRONMENT_KEY, 0).map_err(&fail)?;
            let episode = int_column(&batch, "episode_index").map_err(&fail)?;
            dim = environment.len() / batch.num_rows().max(1);
            for row in 0..batch.num_rows() {
                if last_episode != Some(episode[row]) {
                    episodes.push(TrainingEpisode::default());
                    last_episode = Some(episode[row]);
                }
                let e = episodes.last_mut().expect("pushed above");
                e.states
                    .push(states[row * 8..row * 8 + 8].try_into().expect("8 wide"));
                e.actions
                    .push(actions[row * 8..row * 8 + 8].try_into().expect("8 wide"));
                e.environment
                    .extend_from_slice(&environment[row * dim..(row + 1) * dim]);
            }
        }
    }
    Ok((episodes, dim))
}

/// Both cameras' frames of the dataset `root`, decoded in file order,
/// shrunk to `size` and written straight into `episodes` in order (a
/// v3.0 dataset's videos hold its episodes one after another).
fn read_images(
    root: &Path,
    size: ImageSize,
    episodes: &mut [TrainingEpisode],
) -> Result<(), DatasetReadError> {
    let expected: usize = episodes.iter().map(TrainingEpisode::len).sum();
    for e in episodes.iter_mut() {
        e.images = vec![0; e.len() * size.frame_bytes()];
    }
    for (k, (_, key)) in CAMERAS.iter().enumerate() {
        let mut files = files_under(root, &Path::new("videos").join(key), "mp4")?;
        files.sort();
        // The next frame's episode and frame in it.
        let (mut episode, mut frame, mut found) = (0, 0, 0);
        for file in &files {
            crate::record::video::decode_mp4(file, |from, rgb| {
                found += 1;
                while episodes.get(episode).is_some_and(|e| frame >= e.len()) {
                    (episode, frame) = (episode + 1, 0);
                }
                if let Some(e) = episodes.get_mut(episode) {
                    let at = frame * size.frame_bytes() + k * size.camera_bytes();
                    shrink(rgb, from, size, &mut e.images[at..at + size.camera_bytes()]);
                    frame += 1;
                }
            })
            .map_err(read_error(file))?;
        }
        if found != expected {
            return Err(DatasetReadError::Frames {
                path: root.into(),
                key: (*key).into(),
                found,
                expected,
            });
        }
    }
    Ok(())
}

/// The files ending in `.ext` in the chunk folders of `root/under`.
fn files_under(root: &Path, under: &Path, ext: &str) -> Result<Vec<PathBuf>, DatasetReadError> {
    let data = root.join(under);
    let mut out = Vec::new();
    let chunks = std::fs::read_dir(&data).map_err(|e| DatasetReadError::NotV3 {
        path: root.into(),
        reason: format!("no {}/ folder ({e})", under.display()),
    })?;
    for chunk in chunks.flatten() {
        let Ok(files) = std::fs::read_dir(chunk.path()) else {
            continue;
        };
        out.extend(
            files
                .flatten()
                .map(|f| f.path())
                .filter(|p| p.extension().is_some_and(|e| e == ext)),
        );
    }
    Ok(out)
}

fn read_batches(path: &Path) -> Result<Vec<RecordBatch>, DatasetReadError> {
    let file = std::fs::File::open(path).map_err(read_error(path))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.build())
        .map_err(read_error(path))?;
    reader.map(|b| b.map_err(read_error(path))).collect()
}

/// Column `name` of `batch` as an array of type `A` (`what` names the type for the message).
fn column<'b, A: 'static>(
    batch: &'b RecordBatch,
    name: &str,
    what: &'static str,
) -> Result<&'b A, ColumnError> {
    batch
        .column_by_name(name)
        .ok_or_else(|| ColumnError::Missing(name.into()))?
        .as_any()
        .downcast_ref::<A>()
        .ok_or_else(|| ColumnError::Type {
            name: name.into(),
            expected: what,
        })
}

/// The values of the fixed-size float32 list column `name`, row after row
/// (`width` components each, or any if 0).
fn fixed_rows(batch: &RecordBatch, name: &str, width: usize) -> Result<Vec<f32>, ColumnError> {
    let list: &FixedSizeListArray = column(batch, name, "a fixed-size list")?;
    let d = list.value_length() as usize;
    if width > 0 && d != width {
        return Err(ColumnError::Width {
            name: name.into(),
            found: d,
            expected: width,
        });
    }
    let values = list
        .values()
        .as_any()
        .downcast_ref::<Float32Array>()
        .ok_or_else(|| ColumnError::Type {
            name: name.into(),
            expected: "float32",
        })?;
    let from = list.offset() * d;
    Ok(values.values()[from..from + list.len() * d].to_vec())
}

/// The values of the int64 column `name`.
fn int_column(batch: &RecordBatch, name: &str) -> Result<Vec<i64>, ColumnError> {
    Ok(column::<Int64Array>(batch, name, "int64")?
        .values()
        .to_vec())
}
