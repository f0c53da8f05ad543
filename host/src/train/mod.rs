//! `deformgen train`: a policy learnt from LeRobot v3.0 datasets on the CPU
//! with candle. The `keypoints` policy maps a short history of the 8-D
//! state and the object keypoints to an action chunk through an MLP; the
//! `image` policy maps both cameras' current images (shrunk, through a
//! small convolutional encoder) and a short state history to one;
//! inputs and outputs are normalised with the datasets' `stats.json`; the
//! loss is L1 on the chunk, the optimiser AdamW; whole episodes are held
//! out for validation. Batches are drawn from a generator seeded by the
//! seed and the step, so a run resumed from a checkpoint draws what the
//! uninterrupted run would have, and ends with the same weights.

pub mod adamw;
pub mod checkpoint;
pub mod cnn;
pub mod dataset;
pub mod images;
pub mod mlp;
pub mod network;
pub mod open_loop;
pub mod policy;
pub mod process;
pub mod samples;

use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

use adamw::{AdamW, AdamWSettings};
use checkpoint::{Checkpoint, PolicyConfig, TrainRecord, Validation};
use dataset::{DatasetReadError, STATE_KEY, TrainingData, TrainingEpisode};
use images::ImageSize;
use network::Network;
use samples::{SampleSet, SampleShape};

use crate::record::lerobot::{CAMERAS, ENVIRONMENT_KEY};

/// The policies `train` makes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    /// The 8-D state and the object keypoints, with a short history, to an action chunk (an MLP).
    Keypoints,
    /// Both cameras' images (a small CNN) and the state history to an action chunk.
    Image,
}

impl crate::names::Named for PolicyKind {
    const ALL: &'static [Self] = &[Self::Keypoints, Self::Image];

    fn name(self) -> &'static str {
        PolicyKind::name(self)
    }

    fn help(self) -> &'static str {
        match self {
            Self::Keypoints => {
                "The 8-D state and the object keypoints, with a short history, to an action chunk (an MLP)"
            }
            Self::Image => {
                "Both cameras' images (a small CNN) and the state history to an action chunk"
            }
        }
    }
}

impl PolicyKind {
    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Self::Keypoints => "keypoints",
            Self::Image => "image",
        }
    }

    /// The dataset features it reads, in input order.
    pub fn observation_keys(self) -> Vec<String> {
        match self {
            Self::Keypoints => vec![STATE_KEY.into(), ENVIRONMENT_KEY.into()],
            Self::Image => std::iter::once(STATE_KEY)
                .chain(CAMERAS.iter().map(|(_, key)| *key))
                .map(String::from)
                .collect(),
        }
    }
}

/// Why a policy could not be trained.
#[derive(Debug, Error)]
pub enum TrainError {
    /// A dataset could not be read.
    #[error(transparent)]
    Dataset(#[from] DatasetReadError),
    /// The settings cannot be trained with.
    #[error("{0}")]
    Settings(String),
    /// The checkpoint folder holds a run with other settings.
    #[error(
        "{path} holds a training run with other settings ({existing}); use another --out, or the same settings to resume"
    )]
    OtherRun {
        /// The folder.
        path: PathBuf,
        /// Its settings.
        existing: String,
    },
    /// A checkpoint file could not be read.
    #[error("checkpoint {path}: {reason}")]
    Checkpoint {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        reason: String,
    },
    /// A tensor operation failed.
    #[error("tensor operation: {0}")]
    Tensor(#[from] candle_core::Error),
    /// An atomic write failed.
    #[error(transparent)]
    Atomic(#[from] crate::io::atomic::WriteError),
}

/// Everything a run depends on; a resumed run must have the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainSettings {
    /// The policy.
    pub policy: PolicyKind,
    /// The datasets, in order.
    pub datasets: Vec<PathBuf>,
    /// Optimiser steps in all.
    pub steps: usize,
    /// Samples per step.
    pub batch: usize,
    /// Seed of the weights, the validation split and the batches.
    pub seed: u64,
    /// Worker threads of the tensor operations.
    pub threads: usize,
    /// Frames of observation history.
    pub history: usize,
    /// Actions per chunk.
    pub chunk: usize,
    /// Hidden layers' widths.
    pub hidden: Vec<usize>,
    /// The optimiser.
    pub optimiser: AdamWSettings,
    /// Steps between checkpoints (and validation losses).
    pub checkpoint_every: usize,
    /// Only the first this many episodes of the datasets, in order (all when none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub episodes: Option<usize>,
    /// Leave out this many episodes at the start of the datasets, before
    /// `episodes` counts (none left out when none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skip_episodes: Option<usize>,
    /// The size the image policy shrinks both cameras to (none for the keypoints policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_size: Option<ImageSize>,
}

/// What a finished (or stopped) run reports.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainSummary {
    /// Steps done.
    pub steps_done: usize,
    /// Mean training loss of the first and the last ten steps.
    pub first_and_last: [f64; 2],
    /// The last validation loss, if there are held-out episodes.
    pub validation: Option<f64>,
    /// Steps per second in this process.
    pub steps_per_second: f64,
}

/// Episodes held out for validation: a tenth, at least one when there are two or more.
fn held_out(episodes: usize, seed: u64) -> Vec<usize> {
    if episodes < 2 {
        return Vec::new();
    }
    let count = (episodes / 10).max(1);
    let mut order: Vec<usize> = (0..episodes).collect();
    order.shuffle(&mut StdRng::seed_from_u64(seed ^ 0x005e_ed0f_7a11));
    let mut out = order[..count].to_vec();
    out.sort();
    out
}

/// The batch rows of step `step`: drawn from a generator of the seed and the step alone.
fn batch_rows(seed: u64, step: usize, samples: usize, batch: usize) -> Vec<u32> {
    let mut rng =
        StdRng::seed_from_u64(seed ^ (step as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15));
    (0..batch)
        .map(|_| rng.random_range(0..samples as u32))
        .collect()
}

/// Components of an action: position, quaternion, gripper.
const ACTION_DIM: usize = 8;

/// Rows per batch when a whole sample set is measured.
const MEASURE_ROWS: usize = 256;

/// Rows of the held-out episodes each validation loss measures at the most.
/// All of them, at 200 episodes (20 held out, 9,600 rows) every 100 steps,
/// cost the image policy about as much as its training steps.
const VALIDATION_ROWS: usize = 1024;

/// The rows a validation loss measures: every row of a set of `rows`, or
/// [`VALIDATION_ROWS`] of them evenly spread from the first when it has more.
fn validation_rows(rows: usize) -> Vec<usize> {
    let kept = rows.min(VALIDATION_ROWS);
    (0..kept).map(|k| k * rows / kept).collect()
}

/// The absolute errors of a model's chunks on a sample set, summed.
struct ChunkErrors {
    /// Sums per action component (normalised units).
    sums: [f64; ACTION_DIM],
    /// Actions each sum covers.
    count: usize,
}

impl ChunkErrors {
    /// The mean over every component (the L1 loss).
    fn mean(&self) -> f64 {
        self.sums.iter().sum::<f64>() / (self.count * ACTION_DIM).max(1) as f64
    }
}

/// `model`'s absolute chunk errors on the samples `rows` of `set`.
fn absolute_errors(
    model: &Network,
    set: &SampleSet,
    rows: &[usize],
) -> Result<ChunkErrors, candle_core::Error> {
    let (mut sums, mut count) = ([0f64; ACTION_DIM], 0usize);
    for part in rows.chunks(MEASURE_ROWS) {
        let batch = set.batch(part)?;
        let predicted = model.forward(&batch.dense, batch.images.as_ref())?;
        let actions = batch.targets.elem_count() / ACTION_DIM;
        let per_component = (predicted - &batch.targets)?
            .abs()?
            .reshape((actions, ACTION_DIM))?
            .sum(0)?
            .to_vec1::<f32>()?;
        for (sum, part) in sums.iter_mut().zip(per_component) {
            *sum += part as f64;
        }
        count += actions;
    }
    Ok(ChunkErrors { sums, count })
}

/// Trains the policy of `settings` into the folder `out`, resuming the
/// run there if it has the same settings; `stop_after` ends it (as a kill
/// would) after that step's checkpoint. `on_step` sees every step done.
pub fn train(
    settings: &TrainSettings,
    out: &Path,
    stop_after: Option<usize>,
    mut on_step: impl FnMut(usize) + Send,
) -> Result<TrainSummary, TrainError> {
    if settings.steps == 0 || settings.batch == 0 || settings.history == 0 || settings.chunk == 0 {
        return Err(TrainError::Settings(
            "--steps, --batch, --history and --chunk must be at least 1".into(),
        ));
    }
    let resume = checkpoint::resumable(out);
    let prior = match &resume {
        Some(dir) => {
            let resumed = checkpoint::read_checkpoint::<TrainSettings>(dir)?;
            if resumed.record.settings != *settings {
                return Err(TrainError::OtherRun {
                    path: out.into(),
                    existing: serde_json::to_string(&resumed.record.settings).unwrap_or_default(),
                });
            }
            Some(resumed)
        }
        None if out.join(checkpoint::CONFIG_FILE).exists() => {
            return Err(TrainError::OtherRun {
                path: out.into(),
                existing: "a finished checkpoint without its resume state".into(),
            });
        }
        None => None,
    };
    let image = match (settings.policy, settings.image_size) {
        (PolicyKind::Image, size) => Some(size.unwrap_or(ImageSize::DEFAULT)),
        (PolicyKind::Keypoints, None) => None,
        (PolicyKind::Keypoints, Some(_)) => {
            return Err(TrainError::Settings(
                "--image-size is for the image policy; the keypoints policy sees no images".into(),
            ));
        }
    };
    let mut data = TrainingData::read(&settings.datasets, settings.policy.name(), image)?;
    if let Some(skip) = settings.skip_episodes {
        if skip >= data.episodes.len() {
            return Err(TrainError::Settings(format!(
                "--skip-episodes {skip}: leave at least one of the {} episodes the datasets hold",
                data.episodes.len()
            )));
        }
        data.episodes.drain(..skip);
    }
    if let Some(wanted) = settings.episodes {
        if wanted == 0 || wanted > data.episodes.len() {
            return Err(TrainError::Settings(format!(
                "--episodes {wanted}: give 1 to the {} episodes the datasets hold (after any skipped)",
                data.episodes.len()
            )));
        }
        data.episodes.truncate(wanted);
    }
    let validation_episodes = held_out(data.episodes.len(), settings.seed);
    let (train_set, validation_set): (Vec<&TrainingEpisode>, Vec<&TrainingEpisode>) = {
        let (mut t, mut v) = (Vec::new(), Vec::new());
        for (k, e) in data.episodes.iter().enumerate() {
            match validation_episodes.contains(&k) {
                true => v.push(e),
                false => t.push(e),
            }
        }
        (t, v)
    };
    let shape = SampleShape {
        history: settings.history,
        chunk: settings.chunk,
        // The image policy sees the object through its cameras only.
        environment_dim: match image {
            Some(_) => 0,
            None => data.environment_dim,
        },
    };
    let config = PolicyConfig {
        policy: settings.policy.name().into(),
        observation_keys: settings.policy.observation_keys(),
        shape,
        hidden: settings.hidden.clone(),
        normalisation: data.normalisation.clone(),
        image,
    };
    let train_samples = SampleSet::new(&train_set, shape, &data.normalisation, image);
    let rows = train_samples.rows();
    if rows == 0 {
        return Err(TrainError::Settings("the datasets have no frames".into()));
    }
    let validation = (!validation_set.is_empty()).then(|| {
        let set = SampleSet::new(&validation_set, shape, &data.normalisation, image);
        let rows = validation_rows(set.rows());
        (set, rows)
    });
    std::fs::create_dir_all(out).map_err(|e| TrainError::Write {
        path: out.into(),
        reason: e.to_string(),
    })?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads.max(1))
        .build()
        .map_err(|e| TrainError::Settings(e.to_string()))?;
    pool.install(|| {
        let (model, mut optimiser, mut record) = match prior {
            Some(checkpoint::Resumed {
                model,
                optimiser,
                record,
            }) => {
                let model = Network::from_named(&config, &model).map_err(|reason| {
                    TrainError::Checkpoint {
                        path: out.into(),
                        reason,
                    }
                })?;
                let optimiser = AdamW::from_named(&model.vars(), settings.optimiser, &optimiser)
                    .map_err(|reason| TrainError::Checkpoint {
                        path: out.into(),
                        reason,
                    })?;
                (model, optimiser, record)
            }
            None => {
                let model = Network::new(&config, settings.seed)?;
                let optimiser = AdamW::new(&model.vars(), settings.optimiser)?;
                let record = TrainRecord {
                    settings: settings.clone(),
                    steps_done: 0,
                    loss: Vec::new(),
                    validation: Vec::new(),
                    episodes: [train_set.len(), validation_set.len()],
                    seconds: 0.0,
                };
                (model, optimiser, record)
            }
        };
        let started = Instant::now();
        let seconds_before = record.seconds;
        let from = record.steps_done;
        for step in from..settings.steps {
            let picked: Vec<usize> = batch_rows(settings.seed, step, rows, settings.batch)
                .into_iter()
                .map(|r| r as usize)
                .collect();
            let batch = train_samples.batch(&picked)?;
            let predicted = model.forward(&batch.dense, batch.images.as_ref())?;
            let loss = (predicted - batch.targets)?.abs()?.mean_all()?;
            let grads = loss.backward()?;
            optimiser.update(&model.vars(), &grads)?;
            record.loss.push(loss.to_scalar::<f32>()? as f64);
            record.steps_done = step + 1;
            on_step(record.steps_done);
            let done = record.steps_done == settings.steps;
            let stop = stop_after == Some(record.steps_done);
            if done || stop || record.steps_done % settings.checkpoint_every.max(1) == 0 {
                if let Some((set, rows)) = &validation {
                    record.validation.push(Validation {
                        step: record.steps_done,
                        loss: absolute_errors(&model, set, rows)?.mean(),
                    });
                }
                record.seconds = seconds_before + started.elapsed().as_secs_f64();
                checkpoint::write_checkpoint(
                    out,
                    &Checkpoint {
                        config: &config,
                        model: model.named(),
                        optimiser: optimiser.named()?,
                        record: &record,
                    },
                )?;
            }
            if stop {
                break;
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
        let ten = record.loss.len().min(10);
        let elapsed = started.elapsed().as_secs_f64().max(1e-9);
        Ok(TrainSummary {
            steps_done: record.steps_done,
            first_and_last: [
                mean(&record.loss[..ten]),
                mean(&record.loss[record.loss.len() - ten..]),
            ],
            validation: record.validation.last().map(|v| v.loss),
            steps_per_second: (record.steps_done - from) as f64 / elapsed,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_measures_every_row_of_a_small_set_and_a_spread_of_a_large_one() {
        assert_eq!(validation_rows(5), vec![0, 1, 2, 3, 4]);
        assert_eq!(validation_rows(VALIDATION_ROWS).len(), VALIDATION_ROWS);
        let rows = 10 * VALIDATION_ROWS + 7;
        let kept = validation_rows(rows);
        assert_eq!(kept.len(), VALIDATION_ROWS);
        assert_eq!(kept[0], 0);
        assert!(kept.windows(2).all(|w| w[1] > w[0] && w[1] - w[0] <= 11));
        assert!(*kept.last().unwrap() >= rows - 11);
        assert!(*kept.last().unwrap() < rows);
    }
}
