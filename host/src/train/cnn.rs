//! The image policy's encoder: three 4 x 4 convolutions of stride 2 with
//! ReLU, each halving the image exactly (its sides are multiples of 8),
//! shared by both cameras, each camera's last feature map flattened. The
//! weights are drawn like the dense layers' (uniform in +-1/sqrt(fan-in)),
//! from a seeded generator.

use candle_core::{Result, Tensor, Var};
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::collections::HashMap;

use super::images::ImageSize;
use super::mlp::{WeightBias, named_of, named_var, uniform, vars_of};

/// Each convolution: output channels, kernel size, stride, padding.
const LAYERS: [(usize, usize, usize, usize); 3] = [(16, 4, 2, 1), (32, 4, 2, 1), (32, 4, 2, 1)];

/// One convolution over channel-first images.
struct Conv {
    params: WeightBias,
    stride: usize,
    padding: usize,
}

/// The convolutional encoder of one camera's image.
pub struct ConvEncoder {
    layers: Vec<Conv>,
}

/// The side of a convolution's output.
fn out_side(side: usize, kernel: usize, stride: usize, padding: usize) -> usize {
    (side + 2 * padding).saturating_sub(kernel) / stride + 1
}

impl ConvEncoder {
    /// Features of one camera's image of `size`.
    pub fn features(size: ImageSize) -> usize {
        let (mut w, mut h, mut channels) = (size.width, size.height, 3);
        for (out, kernel, stride, padding) in LAYERS {
            w = out_side(w, kernel, stride, padding);
            h = out_side(h, kernel, stride, padding);
            channels = out;
        }
        w * h * channels
    }

    /// An encoder with weights drawn from `seed`.
    pub fn new(seed: u64) -> Result<Self> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut channels = 3;
        let mut layers = Vec::with_capacity(LAYERS.len());
        for (out, kernel, stride, padding) in LAYERS {
            let fan_in = channels * kernel * kernel;
            let weight = uniform(&mut rng, fan_in, (out, channels, kernel, kernel))?;
            let bias = uniform(&mut rng, fan_in, out)?;
            layers.push(Conv {
                params: WeightBias {
                    weight: Var::from_tensor(&weight)?,
                    bias: Var::from_tensor(&bias)?,
                },
                stride,
                padding,
            });
            channels = out;
        }
        Ok(Self { layers })
    }

    /// The flattened features of a batch of images (N, 3, height, width).
    pub fn forward(&self, images: &Tensor) -> Result<Tensor> {
        let mut h = images.clone();
        for layer in &self.layers {
            let bias = layer.params.bias.as_tensor().reshape((1, (), 1, 1))?;
            h = h
                .conv2d(
                    layer.params.weight.as_tensor(),
                    layer.padding,
                    layer.stride,
                    1,
                    1,
                )?
                .broadcast_add(&bias)?
                .relu()?;
        }
        h.flatten_from(1)
    }

    /// The trainable variables, in a fixed order.
    pub fn vars(&self) -> Vec<&Var> {
        vars_of(self.layers.iter().map(|l| &l.params))
    }

    /// The weights by name (`encoder.K.weight`, `encoder.K.bias`).
    pub fn named(&self) -> HashMap<String, Tensor> {
        named_of("encoder", self.layers.iter().map(|l| &l.params))
    }

    /// The encoder with the weights `named` holds, checked against its layers.
    pub fn from_named(named: &HashMap<String, Tensor>) -> std::result::Result<Self, String> {
        let mut channels = 3;
        let mut layers = Vec::with_capacity(LAYERS.len());
        for (k, (out, kernel, stride, padding)) in LAYERS.into_iter().enumerate() {
            let get = |name: &str, shape: &[usize]| {
                named_var(named, &format!("encoder.{k}.{name}"), shape)
            };
            layers.push(Conv {
                params: WeightBias {
                    weight: get("weight", &[out, channels, kernel, kernel])?,
                    bias: get("bias", &[out])?,
                },
                stride,
                padding,
            });
            channels = out;
        }
        Ok(Self { layers })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_features_match_the_forward_pass_and_the_weights_round_trip() {
        let size = ImageSize {
            width: 24,
            height: 16,
        };
        assert_eq!(ConvEncoder::features(size), 32 * 3 * 2);
        let encoder = ConvEncoder::new(3).unwrap();
        let images = Tensor::zeros(
            (2, 3, size.height, size.width),
            candle_core::DType::F32,
            &candle_core::Device::Cpu,
        )
        .unwrap();
        let out = encoder.forward(&images).unwrap();
        assert_eq!(out.dims(), [2, ConvEncoder::features(size)]);
        let again = ConvEncoder::from_named(&encoder.named()).unwrap();
        let back = again.forward(&images).unwrap();
        let diff = (out - back).unwrap().abs().unwrap().sum_all().unwrap();
        assert_eq!(diff.to_scalar::<f32>().unwrap(), 0.0);
        let mut named = encoder.named();
        named.remove("encoder.1.bias");
        let refused = ConvEncoder::from_named(&named).err().unwrap_or_default();
        assert!(refused.contains("encoder.1.bias"), "{refused}");
    }
}
