//! Strategy (ii) of the paper: independent Gaussian noise of standard
//! deviation `sigma` (metres) on every coordinate of every particle. The
//! host then settles the state; at large sigma the springs stay torn, which
//! is the paper's point about geometric perturbations.

use deformgen_ipc_schemas::export_perturb_plugin;
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Noise {
    /// Standard deviation per coordinate (metres).
    sigma: f32,
}

impl Default for Noise {
    fn default() -> Self {
        Self { sigma: 0.003 }
    }
}

/// The plugin.
#[derive(Default)]
pub struct ParticleNoise;

impl Perturb for ParticleNoise {
    const NAME: &'static str = "particle-noise";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String> {
        let sigma = input.strategy::<Noise>()?.sigma;
        let normal = Normal::new(0.0, sigma).map_err(|e| format!("strategy.sigma {sigma}: {e}"))?;
        let mut rng = StdRng::seed_from_u64(input.seed);
        for (o, p) in out.iter_mut().zip(input.positions) {
            *o = std::array::from_fn(|k| p[k] + normal.sample(&mut rng));
        }
        Ok(Perturbation::Edited)
    }
}

export_perturb_plugin!(ParticleNoise);
