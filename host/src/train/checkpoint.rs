//! A trained policy's folder: `model.safetensors` (the weights),
//! `config.json` (the policy, its observation keys, chunk and
//! normalisation), `train.json` (the settings, the loss of every step, the
//! validation losses) and `loss.png`; and, to resume a killed run,
//! `resume/step_NNNNNNNN/` (weights, optimiser state and progress at a
//! checkpoint) named by `resume.json`, which is replaced atomically once
//! the folder is whole.

use candle_core::{Device, Tensor};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::TrainError;
use super::cnn::ConvEncoder;
use super::dataset::Normalisation;
use super::images::{CAMERA_COUNT, ImageSize};
use super::samples::SampleShape;
use crate::io::atomic::write_json;

/// The weights' file.
pub const MODEL_FILE: &str = "model.safetensors";
/// The policy's description.
pub const CONFIG_FILE: &str = "config.json";
/// The training record.
pub const TRAIN_FILE: &str = "train.json";
/// The loss curve.
pub const LOSS_PLOT: &str = "loss.png";
/// The pointer to the newest resumable checkpoint.
const RESUME_FILE: &str = "resume.json";
/// The optimiser state of a checkpoint.
const OPTIMISER_FILE: &str = "optimiser.safetensors";

/// What a checkpoint's policy is: enough to run it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// The policy kind (`keypoints`, `image`).
    pub policy: String,
    /// The dataset features it reads, in input order.
    pub observation_keys: Vec<String>,
    /// Its input history, chunk and keypoint size.
    pub shape: SampleShape,
    /// The hidden layers' widths.
    pub hidden: Vec<usize>,
    /// Mean and standard deviation of its inputs and outputs.
    pub normalisation: Normalisation,
    /// The size both cameras' images are shrunk to (the image policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<ImageSize>,
}

impl PolicyConfig {
    /// The dense layers' sizes: inputs (with both cameras' features for
    /// the image policy), hidden..., outputs.
    pub fn layer_sizes(&self) -> Vec<usize> {
        let features = self
            .image
            .map_or(0, |size| CAMERA_COUNT * ConvEncoder::features(size));
        let mut sizes = vec![self.shape.inputs() + features];
        sizes.extend(&self.hidden);
        sizes.push(self.shape.outputs());
        sizes
    }
}

/// One validation measurement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Validation {
    /// After this many steps.
    pub step: usize,
    /// Mean L1 loss on the held-out episodes (normalised units).
    pub loss: f64,
}

/// The record of a run, as `train.json` and each checkpoint keep it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainRecord<S> {
    /// The settings the run was made with.
    pub settings: S,
    /// Steps done.
    pub steps_done: usize,
    /// The training loss of every step done (normalised L1 on its batch).
    pub loss: Vec<f64>,
    /// Validation losses at the checkpoints.
    pub validation: Vec<Validation>,
    /// Training episodes and held-out episodes.
    pub episodes: [usize; 2],
    /// Wall seconds spent training, over every resumed part.
    pub seconds: f64,
}

fn write_error(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Write {
        path: path.into(),
        reason: e.to_string(),
    }
}

/// Writes named tensors as safetensors at `path`, by way of a file beside it.
pub fn save_tensors(path: &Path, tensors: &HashMap<String, Tensor>) -> Result<(), TrainError> {
    let partial = path.with_extension("partial");
    candle_core::safetensors::save(tensors, &partial).map_err(|e| write_error(path, e))?;
    std::fs::rename(&partial, path).map_err(|e| write_error(path, e))
}

/// Reads the named tensors of the safetensors file `path`.
pub fn load_tensors(path: &Path) -> Result<HashMap<String, Tensor>, TrainError> {
    candle_core::safetensors::load(path, &Device::Cpu).map_err(|e| TrainError::Checkpoint {
        path: path.into(),
        reason: e.to_string(),
    })
}

/// A checkpoint to write or just read.
pub struct Checkpoint<'a, S> {
    /// The policy.
    pub config: &'a PolicyConfig,
    /// The weights.
    pub model: HashMap<String, Tensor>,
    /// The optimiser's state.
    pub optimiser: HashMap<String, Tensor>,
    /// The record so far.
    pub record: &'a TrainRecord<S>,
}

/// Writes `checkpoint` into `dir`: a resumable step folder, then the
/// pointer to it, then the policy's own files; older step folders go.
pub fn write_checkpoint<S: Serialize>(
    dir: &Path,
    checkpoint: &Checkpoint<S>,
) -> Result<(), TrainError> {
    let resume = dir.join("resume");
    let step_dir = resume.join(format!("step_{:08}", checkpoint.record.steps_done));
    std::fs::create_dir_all(&step_dir).map_err(|e| write_error(&step_dir, e))?;
    save_tensors(&step_dir.join(MODEL_FILE), &checkpoint.model)?;
    save_tensors(&step_dir.join(OPTIMISER_FILE), &checkpoint.optimiser)?;
    write_json(&step_dir.join(TRAIN_FILE), checkpoint.record)?;
    write_json(
        &dir.join(RESUME_FILE),
        &step_dir
            .file_name()
            .map(|n| n.to_string_lossy().to_string()),
    )?;
    if let Ok(entries) = std::fs::read_dir(&resume) {
        for entry in entries.flatten() {
            if entry.path() != step_dir {
                let _ = std::fs::remove_dir_all(entry.path());
            }
        }
    }
    save_tensors(&dir.join(MODEL_FILE), &checkpoint.model)?;
    write_json(&dir.join(CONFIG_FILE), checkpoint.config)?;
    write_json(&dir.join(TRAIN_FILE), checkpoint.record)?;
    let points: Vec<(f64, f64)> = checkpoint
        .record
        .loss
        .iter()
        .enumerate()
        .map(|(k, l)| ((k + 1) as f64, *l))
        .collect();
    let validation: Vec<(f64, f64)> = checkpoint
        .record
        .validation
        .iter()
        .map(|v| (v.step as f64, v.loss))
        .collect();
    let series = [
        crate::analysis::plots::Series {
            name: "training (batch)",
            points,
            style: crate::analysis::plots::Style::Line,
        },
        crate::analysis::plots::Series {
            name: "validation (held-out episodes)",
            points: validation,
            style: crate::analysis::plots::Style::Points,
        },
    ];
    crate::analysis::plots::plot(
        &dir.join(LOSS_PLOT),
        &format!(
            "{} policy: L1 loss on the normalised chunk",
            checkpoint.config.policy
        ),
        ("step", "loss"),
        &series,
    )
    .map_err(|e| write_error(&dir.join(LOSS_PLOT), e))
}

/// The newest resumable checkpoint in `dir`, if there is one: its folder.
pub fn resumable(dir: &Path) -> Option<PathBuf> {
    let text = std::fs::read_to_string(dir.join(RESUME_FILE)).ok()?;
    let name: String = serde_json::from_str(&text).ok()?;
    Some(dir.join("resume").join(name))
}

/// A checkpoint read back to resume from.
pub struct Resumed<S> {
    /// The weights by name.
    pub model: HashMap<String, Tensor>,
    /// The optimiser's state by name.
    pub optimiser: HashMap<String, Tensor>,
    /// The record so far.
    pub record: TrainRecord<S>,
}

/// The weights, optimiser state and record of the checkpoint folder `step_dir`.
pub fn read_checkpoint<S: for<'de> Deserialize<'de>>(
    step_dir: &Path,
) -> Result<Resumed<S>, TrainError> {
    let model = load_tensors(&step_dir.join(MODEL_FILE))?;
    let optimiser = load_tensors(&step_dir.join(OPTIMISER_FILE))?;
    let path = step_dir.join(TRAIN_FILE);
    let record = std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|reason| TrainError::Checkpoint { path, reason })?;
    Ok(Resumed {
        model,
        optimiser,
        record,
    })
}

/// The policy description of the checkpoint folder `dir`.
pub fn read_config(dir: &Path) -> Result<PolicyConfig, TrainError> {
    let path = dir.join(CONFIG_FILE);
    std::fs::read_to_string(&path)
        .map_err(|e| e.to_string())
        .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        .map_err(|reason| TrainError::Checkpoint { path, reason })
}
