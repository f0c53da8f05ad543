//! The keypoints policy's network: dense layers with ReLU between them, on
//! candle tensors, initialised from a seeded generator (uniform in
//! +-1/sqrt(fan-in), PyTorch's default for linear layers), so the same
//! seed gives the same weights.

use candle_core::{DType, Device, Result, Tensor, Var};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::collections::HashMap;

/// A tensor of `shape` drawn uniformly in +-1/sqrt(`fan_in`) from `rng`.
pub(super) fn uniform(
    rng: &mut StdRng,
    fan_in: usize,
    shape: impl Into<candle_core::Shape>,
) -> Result<Tensor> {
    let shape = shape.into();
    let bound = 1.0 / (fan_in as f32).sqrt();
    let values = (0..shape.elem_count())
        .map(|_| rng.random_range(-bound..bound))
        .collect();
    Tensor::from_vec(values, shape, &Device::Cpu)
}

/// The tensor `key` of `named` as a variable, checked to be `shape` f32.
pub(super) fn named_var(
    named: &HashMap<String, Tensor>,
    key: &str,
    shape: &[usize],
) -> std::result::Result<Var, String> {
    let t = named.get(key).ok_or_else(|| format!("no tensor `{key}`"))?;
    if t.dims() != shape || t.dtype() != DType::F32 {
        return Err(format!(
            "`{key}` is {:?} {:?}, not {shape:?} f32",
            t.dims(),
            t.dtype()
        ));
    }
    Var::from_tensor(t).map_err(|e| e.to_string())
}

/// A layer's weight and bias.
pub(super) struct WeightBias {
    /// The weight.
    pub weight: Var,
    /// The bias.
    pub bias: Var,
}

/// The variables of `layers`, weight then bias, layer by layer.
pub(super) fn vars_of<'a>(layers: impl Iterator<Item = &'a WeightBias>) -> Vec<&'a Var> {
    layers.flat_map(|l| [&l.weight, &l.bias]).collect()
}

/// The tensors of `layers` by name: `PREFIX.K.weight`, `PREFIX.K.bias`.
pub(super) fn named_of<'a>(
    prefix: &str,
    layers: impl Iterator<Item = &'a WeightBias>,
) -> HashMap<String, Tensor> {
    let mut out = HashMap::new();
    for (k, l) in layers.enumerate() {
        out.insert(format!("{prefix}.{k}.weight"), l.weight.as_tensor().clone());
        out.insert(format!("{prefix}.{k}.bias"), l.bias.as_tensor().clone());
    }
    out
}

/// One dense layer: `x W^T + b`.
type Dense = WeightBias;

/// A multilayer perceptron.
pub struct Mlp {
    layers: Vec<Dense>,
}

impl Mlp {
    /// A network through `sizes` (inputs, hidden..., outputs), weights drawn with `seed`.
    pub fn new(sizes: &[usize], seed: u64) -> Result<Self> {
        let mut rng = StdRng::seed_from_u64(seed);
        let mut layers = Vec::with_capacity(sizes.len().saturating_sub(1));
        for pair in sizes.windows(2) {
            let (fan_in, fan_out) = (pair[0], pair[1]);
            let weight = uniform(&mut rng, fan_in, (fan_out, fan_in))?;
            let bias = uniform(&mut rng, fan_in, fan_out)?;
            layers.push(Dense {
                weight: Var::from_tensor(&weight)?,
                bias: Var::from_tensor(&bias)?,
            });
        }
        Ok(Self { layers })
    }

    /// The outputs of a batch of inputs (rows).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let mut h = x.clone();
        for (k, layer) in self.layers.iter().enumerate() {
            h = h
                .matmul(&layer.weight.as_tensor().t()?)?
                .broadcast_add(layer.bias.as_tensor())?;
            if k + 1 < self.layers.len() {
                h = h.relu()?;
            }
        }
        Ok(h)
    }

    /// The trainable variables, in a fixed order.
    pub fn vars(&self) -> Vec<&Var> {
        vars_of(self.layers.iter())
    }

    /// The weights by name (`layers.K.weight`, `layers.K.bias`), as safetensors stores them.
    pub fn named(&self) -> HashMap<String, Tensor> {
        named_of("layers", self.layers.iter())
    }

    /// The network of `sizes` with the weights `named` holds, checked against the sizes.
    pub fn from_named(
        sizes: &[usize],
        named: &HashMap<String, Tensor>,
    ) -> std::result::Result<Self, String> {
        let mut layers = Vec::new();
        for (k, pair) in sizes.windows(2).enumerate() {
            let get = |name: &str, shape: &[usize]| {
                named_var(named, &format!("layers.{k}.{name}"), shape)
            };
            layers.push(Dense {
                weight: get("weight", &[pair[1], pair[0]])?,
                bias: get("bias", &[pair[1]])?,
            });
        }
        if named.len() != 2 * layers.len() {
            return Err(format!(
                "{} tensors for {} layers",
                named.len(),
                layers.len()
            ));
        }
        Ok(Self { layers })
    }
}
