//! Strategy (iii) of the paper: a smooth random displacement field, a sum
//! of Gaussian radial basis functions centred on random particles, each
//! with a random displacement of up to `amplitude` (vertical part scaled by
//! `vertical`), width `length_scale`. The host then settles the state.

use deformgen_ipc_schemas::export_perturb_plugin;
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Field {
    /// Number of basis functions.
    centres: usize,
    /// Largest displacement of one basis function (metres).
    amplitude: f32,
    /// Width of a basis function (metres).
    length_scale: f32,
    /// Scale of the vertical displacement relative to the horizontal.
    vertical: f32,
}

impl Default for Field {
    fn default() -> Self {
        Self {
            centres: 6,
            amplitude: 0.04,
            length_scale: 0.08,
            vertical: 0.25,
        }
    }
}

/// The plugin.
#[derive(Default)]
pub struct KinematicField;

impl Perturb for KinematicField {
    const NAME: &'static str = "kinematic-field";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String> {
        let field = input.strategy::<Field>()?;
        if input.positions.is_empty() || field.length_scale <= 0.0 {
            return Err("needs particles and a positive strategy.length_scale".into());
        }
        let mut rng = StdRng::seed_from_u64(input.seed);
        let basis: Vec<([f32; 3], [f32; 3])> = (0..field.centres)
            .map(|_| {
                let centre = input.positions[rng.random_range(0..input.positions.len())];
                let angle = rng.random_range(0.0..std::f32::consts::TAU);
                let size = field.amplitude * rng.random::<f32>();
                let up = field.vertical * field.amplitude * rng.random_range(-1.0..1.0f32);
                (centre, [size * angle.cos(), size * angle.sin(), up])
            })
            .collect();
        let inv = 1.0 / (2.0 * field.length_scale * field.length_scale);
        for (o, p) in out.iter_mut().zip(input.positions) {
            let mut d = [0.0f32; 3];
            for (c, a) in &basis {
                let r2: f32 = (0..3).map(|k| (p[k] - c[k]).powi(2)).sum();
                let w = (-r2 * inv).exp();
                (0..3).for_each(|k| d[k] += w * a[k]);
            }
            *o = std::array::from_fn(|k| p[k] + d[k]);
        }
        Ok(Perturbation::Edited)
    }
}

export_perturb_plugin!(KinematicField);
