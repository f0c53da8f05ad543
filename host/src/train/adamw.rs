//! AdamW (Loshchilov and Hutter 2019, decoupled weight decay) over candle
//! variables, with its moments and step count as named tensors, so a
//! resumed run continues exactly where the checkpoint left it.

use candle_core::backprop::GradStore;
use candle_core::{Result, Tensor, Var};
use std::collections::HashMap;

/// The optimiser's settings.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdamWSettings {
    /// Learning rate.
    pub lr: f64,
    /// First-moment decay.
    pub beta1: f64,
    /// Second-moment decay.
    pub beta2: f64,
    /// Added to the second moment's root.
    pub eps: f64,
    /// Decoupled weight decay.
    pub weight_decay: f64,
}

impl Default for AdamWSettings {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 1e-4,
        }
    }
}

/// AdamW's state for a list of variables.
pub struct AdamW {
    settings: AdamWSettings,
    /// Updates made.
    step: u64,
    /// First and second moment of each variable.
    moments: Vec<(Tensor, Tensor)>,
}

impl AdamW {
    /// Fresh state for `vars`.
    pub fn new(vars: &[&Var], settings: AdamWSettings) -> Result<Self> {
        let moments = vars
            .iter()
            .map(|v| Ok((v.zeros_like()?, v.zeros_like()?)))
            .collect::<Result<_>>()?;
        Ok(Self {
            settings,
            step: 0,
            moments,
        })
    }

    /// Updates `vars` by their gradients in `grads` (a variable without one is left as it is).
    pub fn update(&mut self, vars: &[&Var], grads: &GradStore) -> Result<()> {
        self.step += 1;
        let s = self.settings;
        let t = self.step as i32;
        let (c1, c2) = (1.0 - s.beta1.powi(t), 1.0 - s.beta2.powi(t));
        for (var, (m, v)) in vars.iter().zip(self.moments.iter_mut()) {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            *m = ((&*m * s.beta1)? + (g * (1.0 - s.beta1))?)?;
            *v = ((&*v * s.beta2)? + (g.sqr()? * (1.0 - s.beta2))?)?;
            let m_hat = (&*m / c1)?;
            let v_hat = (&*v / c2)?;
            let step = (m_hat / (v_hat.sqrt()? + s.eps)?)?;
            let decayed = (var.as_tensor() * (1.0 - s.lr * s.weight_decay))?;
            var.set(&(decayed - (step * s.lr)?)?)?;
        }
        Ok(())
    }

    /// The state as named tensors (`m.K`, `v.K`, `step`).
    pub fn named(&self) -> Result<HashMap<String, Tensor>> {
        let mut out = HashMap::new();
        for (k, (m, v)) in self.moments.iter().enumerate() {
            out.insert(format!("m.{k}"), m.clone());
            out.insert(format!("v.{k}"), v.clone());
        }
        out.insert(
            "step".into(),
            Tensor::new(&[self.step as f64], &candle_core::Device::Cpu)?,
        );
        Ok(out)
    }

    /// The state `named` holds for `vars`, checked against their shapes.
    pub fn from_named(
        vars: &[&Var],
        settings: AdamWSettings,
        named: &HashMap<String, Tensor>,
    ) -> std::result::Result<Self, String> {
        let mut moments = Vec::with_capacity(vars.len());
        for (k, var) in vars.iter().enumerate() {
            let get = |name: String| -> std::result::Result<Tensor, String> {
                let t = named
                    .get(&name)
                    .ok_or_else(|| format!("no tensor `{name}`"))?;
                if t.dims() != var.dims() {
                    return Err(format!("`{name}` is {:?}, not {:?}", t.dims(), var.dims()));
                }
                Ok(t.clone())
            };
            moments.push((get(format!("m.{k}"))?, get(format!("v.{k}"))?));
        }
        let step = named
            .get("step")
            .and_then(|t| t.to_vec1::<f64>().ok())
            .and_then(|v| v.first().copied())
            .ok_or("no `step`")? as u64;
        Ok(Self {
            settings,
            step,
            moments,
        })
    }
}
