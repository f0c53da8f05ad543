//! Spring strains of a state, |L / L0 - 1| over every spring, and their
//! percentiles: what the plausibility bounds and the fidelity scenes read.

use serde::Serialize;

use crate::sim::body::{Body, ParticleState};

/// Percentiles of the spring strains of one state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Strains {
    /// The largest strain.
    pub max: f32,
    /// The 99th percentile.
    pub p99: f32,
    /// The 90th percentile.
    pub p90: f32,
    /// The median.
    pub p50: f32,
}

impl Strains {
    /// The strain percentiles of `state` of `body` (the value at index
    /// floor(q N) of the sorted strains); zeros for a body without springs.
    pub fn of(body: &Body, state: &ParticleState) -> Self {
        let springs = body.springs();
        let mut all: Vec<f32> = (0..springs.len())
            .map(|k| {
                let length =
                    state.x[springs.a[k] as usize].distance(state.x[springs.b[k] as usize]);
                (length / springs.rest_length[k] - 1.0).abs()
            })
            .collect();
        all.sort_unstable_by(f32::total_cmp);
        let at = |q: f64| {
            all.get(((all.len() as f64 * q) as usize).min(all.len().saturating_sub(1)))
                .copied()
                .unwrap_or(0.0)
        };
        Self {
            max: at(1.0),
            p99: at(0.99),
            p90: at(0.90),
            p50: at(0.50),
        }
    }
}
