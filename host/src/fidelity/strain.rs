//! Spring strains of a state: |L / L0 - 1| over every spring.

use serde::Serialize;

use crate::sim::body::{Body, ParticleState};

/// Percentiles of the spring strains of one state.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Strains {
    /// The largest strain.
    pub max: f64,
    /// The 99th percentile.
    pub p99: f64,
    /// The 90th percentile.
    pub p90: f64,
    /// The median.
    pub p50: f64,
}

/// The strain percentiles of `state` (nearest rank); zeros for a body without springs.
pub fn strains(body: &Body, state: &ParticleState) -> Strains {
    let s = body.springs();
    let mut all: Vec<f64> = (0..s.len())
        .map(|k| {
            let len = state.x[s.a[k] as usize].distance(state.x[s.b[k] as usize]);
            ((len / s.rest_length[k]) as f64 - 1.0).abs()
        })
        .collect();
    all.sort_by(f64::total_cmp);
    let rank = |q: f64| {
        if all.is_empty() {
            0.0
        } else {
            all[((q * all.len() as f64).ceil() as usize).clamp(1, all.len()) - 1]
        }
    };
    Strains {
        max: rank(1.0),
        p99: rank(0.99),
        p90: rank(0.90),
        p50: rank(0.50),
    }
}
