//! The networks `train` makes, behind one type: the keypoints policy's
//! MLP over the state and keypoint history, or the image policy's
//! convolutional encoder (shared by both cameras) whose features join the
//! state history in an MLP head.

use candle_core::{Result, Tensor, Var};
use std::collections::HashMap;

use super::checkpoint::PolicyConfig;
use super::cnn::ConvEncoder;
use super::images::CAMERA_COUNT;
use super::mlp::Mlp;

/// Mixed into the seed of the image policy's encoder, so that it and the
/// head draw different weights.
const ENCODER_SEED: u64 = 0x00e1_c0de_5eed;

/// A policy's network.
pub enum Network {
    /// The keypoints policy.
    Keypoints(Mlp),
    /// The image policy.
    Image {
        /// The encoder of each camera's image.
        encoder: ConvEncoder,
        /// The head over the state history and both cameras' features.
        head: Mlp,
    },
}

impl Network {
    /// The network `config` describes, weights drawn from `seed`.
    pub fn new(config: &PolicyConfig, seed: u64) -> Result<Self> {
        let head = Mlp::new(&config.layer_sizes(), seed)?;
        Ok(match config.image {
            None => Self::Keypoints(head),
            Some(_) => Self::Image {
                encoder: ConvEncoder::new(seed ^ ENCODER_SEED)?,
                head,
            },
        })
    }

    /// The network `config` describes with the weights `named` holds,
    /// checked against it.
    pub fn from_named(
        config: &PolicyConfig,
        named: &HashMap<String, Tensor>,
    ) -> std::result::Result<Self, String> {
        let sizes = config.layer_sizes();
        if config.image.is_none() {
            return Mlp::from_named(&sizes, named).map(Self::Keypoints);
        }
        let (encoder, head): (HashMap<_, _>, HashMap<_, _>) = named
            .iter()
            .map(|(k, v)| (k.clone(), v.clone()))
            .partition(|(k, _)| k.starts_with("encoder."));
        let encoder = ConvEncoder::from_named(&encoder)?;
        if named.len() - head.len() != encoder.vars().len() {
            return Err(format!(
                "{} encoder tensors for {} in the encoder",
                named.len() - head.len(),
                encoder.vars().len()
            ));
        }
        let head = Mlp::from_named(&sizes, &head)?;
        Ok(Self::Image { encoder, head })
    }

    /// The outputs of a batch: `dense` (rows of state history and keypoints)
    /// and, for the image policy, `images` (both cameras of each row, in
    /// order: rows x cameras, 3, height, width).
    pub fn forward(&self, dense: &Tensor, images: Option<&Tensor>) -> Result<Tensor> {
        match self {
            Self::Keypoints(mlp) => mlp.forward(dense),
            Self::Image { encoder, head } => {
                let images = images.ok_or_else(|| {
                    candle_core::Error::Msg("the image policy was given no images".into())
                })?;
                let rows = dense.dim(0)?;
                let features = encoder.forward(images)?;
                let features = features.reshape((rows, CAMERA_COUNT * features.dim(1)?))?;
                head.forward(&Tensor::cat(&[dense, &features], 1)?)
            }
        }
    }

    /// The trainable variables, in a fixed order.
    pub fn vars(&self) -> Vec<&Var> {
        match self {
            Self::Keypoints(mlp) => mlp.vars(),
            Self::Image { encoder, head } => {
                let mut vars = encoder.vars();
                vars.extend(head.vars());
                vars
            }
        }
    }

    /// The weights by name, as safetensors stores them (the head's as the
    /// keypoints policy's MLP names them, the encoder's `encoder.K.*`).
    pub fn named(&self) -> HashMap<String, Tensor> {
        match self {
            Self::Keypoints(mlp) => mlp.named(),
            Self::Image { encoder, head } => {
                let mut named = head.named();
                named.extend(encoder.named());
                named
            }
        }
    }
}
