//! A checkpoint's open-loop error on the demonstrations of any datasets:
//! from each frame's observations it predicts a chunk, which is set
//! against the actions the demonstration took next, in the checkpoint's
//! own normalisation (the units of its training and validation loss) and
//! in the action's units. Held-out demonstrations (a test split's) tell
//! how well the policy fits states it never trained on, before any
//! closed-loop rollout.

use serde::Serialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::dataset::{DatasetReadError, TrainingData, TrainingEpisode};
use super::policy::load_checkpoint;
use super::samples::SampleSet;
use super::{ACTION_DIM, TrainError, absolute_errors};

/// Why a checkpoint's open-loop error could not be measured.
#[derive(Debug, Error)]
pub enum OpenLoopError {
    /// The checkpoint could not be loaded.
    #[error("cannot load the checkpoint: {0}")]
    Checkpoint(#[source] TrainError),
    /// A dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] DatasetReadError),
    /// The datasets' keypoints are not the checkpoint's.
    #[error(
        "the datasets have {found} keypoint components where the checkpoint reads {expected}: they are of another task or keypoint count"
    )]
    Keypoints {
        /// Components in the datasets.
        found: usize,
        /// Components the checkpoint reads.
        expected: usize,
    },
    /// The datasets hold no frames.
    #[error("the datasets hold no frames")]
    Empty,
    /// A tensor operation failed.
    #[error("tensor operation: {0}")]
    Tensor(#[from] candle_core::Error),
    /// The worker threads could not be started.
    #[error("cannot start {threads} threads: {reason}")]
    Threads {
        /// Threads asked for.
        threads: usize,
        /// Why.
        reason: String,
    },
}

/// A checkpoint's open-loop error on some demonstrations.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OpenLoopScore {
    /// Episodes measured.
    pub episodes: usize,
    /// Frames measured (one predicted chunk each).
    pub frames: usize,
    /// Mean L1 error in the checkpoint's normalisation (the training loss's units).
    pub normalised: f64,
    /// Mean absolute error of each action component (x, y, z in metres;
    /// the quaternion's w, x, y, z; the gripper in [0, 1]), over every
    /// action of every chunk.
    pub by_component: [f64; ACTION_DIM],
}

/// The open-loop error of the checkpoint in `checkpoint` on every frame of
/// the LeRobot v3.0 `datasets`, computed on `threads` threads.
pub fn open_loop_score(
    checkpoint: &Path,
    datasets: &[PathBuf],
    threads: usize,
) -> Result<OpenLoopScore, OpenLoopError> {
    let (config, model) = load_checkpoint(checkpoint).map_err(OpenLoopError::Checkpoint)?;
    let data = TrainingData::read(datasets, &config.policy, config.image)?;
    if config.image.is_none() && data.environment_dim != config.shape.environment_dim {
        return Err(OpenLoopError::Keypoints {
            found: data.environment_dim,
            expected: config.shape.environment_dim,
        });
    }
    let episodes: Vec<&TrainingEpisode> = data.episodes.iter().collect();
    let set = SampleSet::new(&episodes, config.shape, &config.normalisation, config.image);
    if set.rows() == 0 {
        return Err(OpenLoopError::Empty);
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| OpenLoopError::Threads {
            threads,
            reason: e.to_string(),
        })?;
    let every_row: Vec<usize> = (0..set.rows()).collect();
    let errors = pool.install(|| absolute_errors(&model, &set, &every_row))?;
    let std = &config.normalisation.action.std;
    Ok(OpenLoopScore {
        episodes: episodes.len(),
        frames: set.rows(),
        normalised: errors.mean(),
        by_component: std::array::from_fn(|k| errors.sums[k] / errors.count as f64 * std[k] as f64),
    })
}
