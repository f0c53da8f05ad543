//! Training samples: for frame t of an episode, the normalised state and
//! keypoints of frames t, t-1, ... (a short history, clamped at the
//! episode's start; no keypoints for the image policy, which sees frame
//! t's images instead), and the normalised actions of frames t .. t+H-1
//! (clamped at its end) as the target chunk.

use candle_core::{Device, Tensor};

use super::dataset::{Normalisation, TrainingEpisode};
use super::images::{CAMERA_COUNT, ImageSize, to_network};

/// The shape of a policy's inputs and outputs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct SampleShape {
    /// Frames of observation history (1: the current frame alone).
    pub history: usize,
    /// Actions per chunk.
    pub chunk: usize,
    /// Components of the environment state.
    pub environment_dim: usize,
}

impl SampleShape {
    /// Inputs per sample: state and keypoints, for each frame of history.
    pub fn inputs(&self) -> usize {
        self.history * (8 + self.environment_dim)
    }

    /// Outputs per sample: the chunk's actions.
    pub fn outputs(&self) -> usize {
        self.chunk * 8
    }
}

/// The input of one observation history (most recent frame first), normalised.
pub fn observation_input(
    shape: &SampleShape,
    normalisation: &Normalisation,
    frames: &[([f32; 8], &[f32])],
) -> Vec<f32> {
    let mut input = Vec::with_capacity(shape.inputs());
    for k in 0..shape.history {
        let (state, environment) = frames[k.min(frames.len() - 1)];
        let mut s = state.to_vec();
        normalisation.state.normalise(&mut s);
        let mut e = environment.to_vec();
        normalisation.environment.normalise(&mut e);
        input.extend(s);
        input.extend(e);
    }
    input
}

/// Every frame of `episodes` as (input, target) rows, row after row.
pub fn samples(
    episodes: &[&TrainingEpisode],
    shape: &SampleShape,
    normalisation: &Normalisation,
) -> (Vec<f32>, Vec<f32>) {
    let (mut inputs, mut targets) = (Vec::new(), Vec::new());
    let d = shape.environment_dim;
    for e in episodes {
        for t in 0..e.len() {
            let frames: Vec<([f32; 8], &[f32])> = (0..shape.history)
                .map(|k| {
                    let f = t.saturating_sub(k);
                    (e.states[f], &e.environment[f * d..(f + 1) * d])
                })
                .collect();
            inputs.extend(observation_input(shape, normalisation, &frames));
            let mut chunk: Vec<f32> = (0..shape.chunk)
                .flat_map(|k| e.actions[(t + k).min(e.len() - 1)])
                .collect();
            normalisation.action.normalise(&mut chunk);
            targets.extend(chunk);
        }
    }
    (inputs, targets)
}

/// Every frame of some episodes as samples, ready to batch; the images
/// stay in the episodes, borrowed.
pub struct SampleSet<'a> {
    shape: SampleShape,
    image: Option<ImageSize>,
    inputs: Vec<f32>,
    targets: Vec<f32>,
    /// Each row's frame images (channel-first bytes), for the image policy.
    images: Vec<&'a [u8]>,
}

/// One batch, as the network takes it.
pub struct Batch {
    /// Rows of state history (and keypoints).
    pub dense: Tensor,
    /// Both cameras' images of each row (rows x cameras, 3, height, width).
    pub images: Option<Tensor>,
    /// The target chunks.
    pub targets: Tensor,
}

impl<'a> SampleSet<'a> {
    /// The samples of `episodes`, with their images at `image` if given.
    pub fn new(
        episodes: &[&'a TrainingEpisode],
        shape: SampleShape,
        normalisation: &Normalisation,
        image: Option<ImageSize>,
    ) -> Self {
        let (inputs, targets) = samples(episodes, &shape, normalisation);
        let images = match image {
            Some(size) => episodes
                .iter()
                .flat_map(|e| e.images.chunks_exact(size.frame_bytes()))
                .collect(),
            None => Vec::new(),
        };
        Self {
            shape,
            image,
            inputs,
            targets,
            images,
        }
    }

    /// Samples held.
    pub fn rows(&self) -> usize {
        self.inputs.len() / self.shape.inputs().max(1)
    }

    /// The batch of `rows`, in their order.
    pub fn batch(&self, rows: &[usize]) -> candle_core::Result<Batch> {
        let (d_in, d_out) = (self.shape.inputs(), self.shape.outputs());
        let gather = |values: &[f32], width: usize| -> Vec<f32> {
            rows.iter()
                .flat_map(|&r| values[r * width..(r + 1) * width].iter().copied())
                .collect()
        };
        let dense = Tensor::from_vec(gather(&self.inputs, d_in), (rows.len(), d_in), &Device::Cpu)?;
        let targets = Tensor::from_vec(
            gather(&self.targets, d_out),
            (rows.len(), d_out),
            &Device::Cpu,
        )?;
        let images = match self.image {
            None => None,
            Some(size) => {
                let mut values = Vec::with_capacity(rows.len() * size.frame_bytes());
                for &r in rows {
                    to_network(self.images[r], &mut values);
                }
                let shape = (rows.len() * CAMERA_COUNT, 3, size.height, size.width);
                Some(Tensor::from_vec(values, shape, &Device::Cpu)?)
            }
        };
        Ok(Batch {
            dense,
            images,
            targets,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::dataset::MeanStd;
    use super::*;

    #[test]
    fn history_clamps_at_the_start_and_the_chunk_at_the_end() {
        let unit = |d: usize| MeanStd {
            mean: vec![0.0; d],
            std: vec![1.0; d],
        };
        let normalisation = Normalisation {
            state: unit(8),
            environment: unit(3),
            action: unit(8),
        };
        let episode = TrainingEpisode {
            states: (0..3).map(|t| [t as f32; 8]).collect(),
            environment: (0..9).map(|v| v as f32).collect(),
            actions: (0..3).map(|t| [10.0 + t as f32; 8]).collect(),
            images: Vec::new(),
        };
        let shape = SampleShape {
            history: 2,
            chunk: 2,
            environment_dim: 3,
        };
        let (inputs, targets) = samples(&[&episode], &shape, &normalisation);
        assert_eq!(inputs.len(), 3 * shape.inputs());
        assert_eq!(targets.len(), 3 * shape.outputs());
        // Frame 0: its own observation twice.
        assert_eq!(inputs[..11], inputs[11..22]);
        // Frame 2's history: frame 2, then frame 1 (keypoints 6..9, then 3..6).
        let frame2 = &inputs[2 * 22..3 * 22];
        assert_eq!(frame2[8..11], [6.0, 7.0, 8.0]);
        assert_eq!(frame2[19..22], [3.0, 4.0, 5.0]);
        // Frame 2's chunk: its action, then its action again (the episode ends).
        assert_eq!(targets[2 * 16..3 * 16], [12.0; 16]);
    }
}
