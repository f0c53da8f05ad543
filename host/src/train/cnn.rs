//! The image policy's encoder: three 4 x 4 convolutions of stride 2 and
//! padding 1 with ReLU, each halving the image exactly (its sides are
//! multiples of 8), shared by both cameras, each camera's last feature map
//! flattened. The weights are drawn like the dense layers' (uniform in
//! +-1/sqrt(fan-in)), from a seeded generator.
//!
//! Each convolution is computed as one matrix product per image over its
//! 4 x 4 patches, which are four shifted windows of the padded image's
//! 2 x 2 phases: reshapes, slices and copies, whose gradients are copies
//! too. candle's own `conv2d` takes its input's gradient through a direct
//! transposed convolution that is several times slower on the CPU (and
//! computes it for the images too, which need none); gathering the
//! patches by index instead made the gradient a scatter-add, a sixth of a
//! training step.

use candle_core::{Result, Tensor, Var};
use rand::SeedableRng;
use rand::rngs::StdRng;
use std::collections::HashMap;

use super::images::ImageSize;
use super::mlp::{WeightBias, named_of, named_var, uniform, vars_of};

/// Each convolution's output channels.
const CHANNELS: [usize; 3] = [16, 32, 32];
/// The kernel's side; the stride is 2 and the padding 1.
const KERNEL: usize = 4;

/// The convolutional encoder of one camera's image.
pub struct ConvEncoder {
    layers: Vec<WeightBias>,
}

/// The 4 x 4, stride 2, padding 1 convolution of `x` (N, C, H, W; H and W
/// even) with `weight` (O, C, 4, 4) and `bias` (O): (N, O, H/2, W/2).
pub fn conv_halving(x: &Tensor, weight: &Tensor, bias: &Tensor) -> Result<Tensor> {
    let (n, c, h, w) = x.dims4()?;
    let o = weight.dim(0)?;
    let (ho, wo) = (h / 2, w / 2);
    // The padded image's 2 x 2 phases (row parity a, column parity b) as
    // 4C channels (a, b, c) of an (H/2 + 1) x (W/2 + 1) image: kernel row
    // 2p + a and column 2q + b of output pixel (i, j) is then phase (a, b)
    // at (i + p, j + q), so the convolution is a 2 x 2 stride-1 one.
    let phases = x
        .pad_with_zeros(2, 1, 1)?
        .pad_with_zeros(3, 1, 1)?
        .reshape((n, c, ho + 1, 2, wo + 1, 2))?
        .permute((0, 3, 5, 1, 2, 4))?
        .contiguous()?
        .reshape((n, 4 * c, ho + 1, wo + 1))?;
    // Columns (p, q, a, b, c) by output pixel, one matrix per image.
    let windows = [(0, 0), (0, 1), (1, 0), (1, 1)]
        .into_iter()
        .map(|(p, q)| phases.narrow(2, p, ho)?.narrow(3, q, wo))
        .collect::<Result<Vec<_>>>()?;
    let columns = Tensor::cat(&windows, 1)?.reshape((n, 16 * c, ho * wo))?;
    // The weight's (c, 2p + a, 2q + b) in the columns' order.
    let kernel = weight
        .reshape((o, c, 2, 2, 2, 2))?
        .permute((0, 2, 4, 3, 5, 1))?
        .contiguous()?
        .reshape((o, 16 * c))?;
    kernel
        .broadcast_matmul(&columns)?
        .broadcast_add(&bias.reshape((o, 1))?)?
        .reshape((n, o, ho, wo))
}

impl ConvEncoder {
    /// Features of one camera's image of `size` (sides multiples of 8).
    pub fn features(size: ImageSize) -> usize {
        let halvings = 1 << CHANNELS.len();
        (size.width / halvings) * (size.height / halvings) * CHANNELS[CHANNELS.len() - 1]
    }

    /// An encoder with weights drawn from `seed`.
    pub fn new(seed: u64) -> Result<Self> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut channels = 3;
        let mut layers = Vec::with_capacity(CHANNELS.len());
        for out in CHANNELS {
            let fan_in = channels * KERNEL * KERNEL;
            let weight = uniform(&mut rng, fan_in, (out, channels, KERNEL, KERNEL))?;
            let bias = uniform(&mut rng, fan_in, out)?;
            layers.push(WeightBias {
                weight: Var::from_tensor(&weight)?,
                bias: Var::from_tensor(&bias)?,
            });
            channels = out;
        }
        Ok(Self { layers })
    }

    /// The flattened features of a batch of images (N, 3, height, width).
    pub fn forward(&self, images: &Tensor) -> Result<Tensor> {
        let mut h = images.clone();
        for layer in &self.layers {
            h = conv_halving(&h, layer.weight.as_tensor(), layer.bias.as_tensor())?.relu()?;
        }
        h.flatten_from(1)
    }

    /// The trainable variables, in a fixed order.
    pub fn vars(&self) -> Vec<&Var> {
        vars_of(self.layers.iter())
    }

    /// The weights by name (`encoder.K.weight`, `encoder.K.bias`).
    pub fn named(&self) -> HashMap<String, Tensor> {
        named_of("encoder", self.layers.iter())
    }

    /// The encoder with the weights `named` holds, checked against its layers.
    pub fn from_named(named: &HashMap<String, Tensor>) -> std::result::Result<Self, String> {
        let mut channels = 3;
        let mut layers = Vec::with_capacity(CHANNELS.len());
        for (k, out) in CHANNELS.into_iter().enumerate() {
            let get = |name: &str, shape: &[usize]| {
                named_var(named, &format!("encoder.{k}.{name}"), shape)
            };
            layers.push(WeightBias {
                weight: get("weight", &[out, channels, KERNEL, KERNEL])?,
                bias: get("bias", &[out])?,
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
    fn the_halving_convolution_is_candles_conv2d_and_so_are_its_gradients() {
        use candle_core::{Device, Var};
        let mut rng = StdRng::seed_from_u64(5);
        let x = Var::from_tensor(&uniform(&mut rng, 1, (2, 3, 8, 12)).unwrap()).unwrap();
        let weight = Var::from_tensor(&uniform(&mut rng, 1, (5, 3, 4, 4)).unwrap()).unwrap();
        let bias = uniform(&mut rng, 1, 5).unwrap();
        let ours = conv_halving(x.as_tensor(), weight.as_tensor(), &bias).unwrap();
        let theirs = x
            .as_tensor()
            .conv2d(weight.as_tensor(), 1, 2, 1, 1)
            .unwrap()
            .broadcast_add(&bias.reshape((1, 5, 1, 1)).unwrap())
            .unwrap();
        assert_eq!(ours.dims(), [2, 5, 4, 6]);
        let largest = |t: Tensor| {
            t.abs()
                .unwrap()
                .max_all()
                .unwrap()
                .to_scalar::<f32>()
                .unwrap()
        };
        assert!(largest((&ours - &theirs).unwrap()) < 1e-5);
        let weights = Tensor::arange(0f32, 240.0, &Device::Cpu)
            .unwrap()
            .reshape((2, 5, 4, 6))
            .unwrap();
        let gradient = |out: Tensor| {
            let grads = (out * &weights)
                .unwrap()
                .sum_all()
                .unwrap()
                .backward()
                .unwrap();
            let of = |var: &Var| grads.get(var.as_tensor()).unwrap().clone();
            (of(&weight), of(&x))
        };
        let ((w_ours, x_ours), (w_theirs, x_theirs)) = (gradient(ours), gradient(theirs));
        assert!(largest((w_ours - w_theirs).unwrap()) < 1e-2);
        assert!(largest((x_ours - x_theirs).unwrap()) < 1e-2);
    }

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
