//! The paper's state-coverage analysis: every state against the source,
//! split into a rigid part and a non-rigid residual, and the principal
//! components of all the states together.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

use super::procrustes::{RigidSplit, split};

/// One state's place in the analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StatePoint {
    /// The strategy (group) it came from.
    pub strategy: String,
    /// Its index in its run.
    pub index: u64,
    /// Its rigid part and residual.
    pub split: RigidSplit,
    /// Its coordinates on the first two principal components, per particle
    /// (the component's length over the square root of the particle count, metres).
    pub pc: [f64; 2],
}

/// Summary figures of one strategy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrategySummary {
    /// The strategy.
    pub strategy: String,
    /// Its states.
    pub states: usize,
    /// Median rotation of the rigid part (degrees).
    pub median_rotation_deg: f64,
    /// Median translation of the rigid part (metres).
    pub median_translation: f64,
    /// Median RMS particle motion of the rigid part (metres).
    pub median_rigid_rms: f64,
    /// Median non-rigid residual RMS (metres).
    pub median_residual_rms: f64,
    /// Largest non-rigid residual RMS (metres).
    pub max_residual_rms: f64,
    /// RMS spread of its states on the first two principal components (metres).
    pub pc_spread: f64,
}

/// The whole analysis.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Coverage {
    /// Fraction of the variance on the first two principal components.
    pub explained: [f64; 2],
    /// Per strategy.
    pub strategies: Vec<StrategySummary>,
    /// Per state.
    pub states: Vec<StatePoint>,
}

/// The median of `values` (0 for none).
pub(crate) fn median(mut values: Vec<f64>) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_unstable_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// A group of states: its strategy name and (index, positions) per state.
pub struct Group {
    /// The strategy.
    pub strategy: String,
    /// The states, each N x 3 in the source's particle order.
    pub states: Vec<(u64, Vec<[f32; 3]>)>,
}

/// Analyses `groups` of states against `source`. Every state has the source's particle count.
pub fn analyse(source: &[[f32; 3]], groups: &[Group]) -> Coverage {
    let all: Vec<(&str, u64, &Vec<[f32; 3]>)> = groups
        .iter()
        .flat_map(|g| {
            g.states
                .iter()
                .map(move |(i, x)| (g.strategy.as_str(), *i, x))
        })
        .collect();
    let (pcs, explained) = principal_components(&all.iter().map(|s| s.2).collect::<Vec<_>>());
    let states: Vec<StatePoint> = all
        .iter()
        .zip(pcs)
        .map(|((strategy, index, x), pc)| {
            let split = split(source, x);
            StatePoint {
                strategy: strategy.to_string(),
                index: *index,
                split,
                pc,
            }
        })
        .collect();
    let strategies = groups
        .iter()
        .map(|g| {
            let mine: Vec<&StatePoint> =
                states.iter().filter(|s| s.strategy == g.strategy).collect();
            let count = mine.len().max(1) as f64;
            let mean = [0, 1].map(|k| mine.iter().map(|s| s.pc[k]).sum::<f64>() / count);
            let spread = (mine
                .iter()
                .map(|s| (s.pc[0] - mean[0]).powi(2) + (s.pc[1] - mean[1]).powi(2))
                .sum::<f64>()
                / count)
                .sqrt();
            let of = |f: fn(&StatePoint) -> f64| mine.iter().map(|s| f(s)).collect::<Vec<_>>();
            StrategySummary {
                strategy: g.strategy.clone(),
                states: mine.len(),
                median_rotation_deg: median(of(|s| s.split.rotation_deg)),
                median_translation: median(of(|s| s.split.translation)),
                median_rigid_rms: median(of(|s| s.split.rigid_rms)),
                median_residual_rms: median(of(|s| s.split.residual_rms)),
                max_residual_rms: of(|s| s.split.residual_rms).into_iter().fold(0.0, f64::max),
                pc_spread: spread,
            }
        })
        .collect();
    Coverage {
        explained,
        strategies,
        states,
    }
}

/// Each state's coordinates on the first two principal components of all
/// of them (from the eigenvectors of their Gram matrix), and the fraction
/// of the variance each carries. Coordinates are per particle: RMS metres.
fn principal_components(states: &[&Vec<[f32; 3]>]) -> (Vec<[f64; 2]>, [f64; 2]) {
    let m = states.len();
    if m == 0 {
        return (Vec::new(), [0.0; 2]);
    }
    let d = states[0].len() * 3;
    let mut mean = vec![0.0f64; d];
    for s in states {
        for (k, v) in s.iter().flatten().enumerate() {
            mean[k] += *v as f64 / m as f64;
        }
    }
    let centred: Vec<Vec<f64>> = states
        .iter()
        .map(|s| {
            s.iter()
                .flatten()
                .zip(&mean)
                .map(|(v, c)| *v as f64 - c)
                .collect()
        })
        .collect();
    let gram = DMatrix::from_fn(m, m, |i, j| {
        centred[i]
            .iter()
            .zip(&centred[j])
            .map(|(a, b)| a * b)
            .sum::<f64>()
    });
    let eigen = SymmetricEigen::new(gram);
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[b].total_cmp(&eigen.eigenvalues[a]));
    let total: f64 = eigen.eigenvalues.iter().map(|l| l.max(0.0)).sum();
    let mut pcs = vec![[0.0f64; 2]; m];
    let mut explained = [0.0; 2];
    for (c, &k) in order.iter().take(2).enumerate() {
        let lambda = eigen.eigenvalues[k].max(0.0);
        explained[c] = if total > 0.0 { lambda / total } else { 0.0 };
        let scale = lambda.sqrt() / (d as f64 / 3.0).sqrt();
        for (i, pc) in pcs.iter_mut().enumerate() {
            pc[c] = eigen.eigenvectors[(i, k)] * scale;
        }
    }
    (pcs, explained)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_copies_have_no_residual_and_the_components_follow_the_spread() {
        let source: Vec<[f32; 3]> = (0..20).map(|k| [k as f32 * 0.01, 0.0, 0.0]).collect();
        let shifted = |dx: f32| source.iter().map(|p| [p[0] + dx, p[1], p[2]]).collect();
        let bent = |a: f32| {
            source
                .iter()
                .map(|p| [p[0], a * (p[0] * 20.0).sin(), p[2]])
                .collect()
        };
        let groups = [
            Group {
                strategy: "rigid".into(),
                states: (0..4).map(|k| (k, shifted(0.05 * k as f32))).collect(),
            },
            Group {
                strategy: "bent".into(),
                states: (0..4).map(|k| (k, bent(0.01 * (k + 1) as f32))).collect(),
            },
        ];
        let coverage = analyse(&source, &groups);
        let [rigid, bent] = [&coverage.strategies[0], &coverage.strategies[1]];
        assert!(rigid.max_residual_rms < 1e-6, "{rigid:?}");
        assert!(bent.median_residual_rms > 1e-3, "{bent:?}");
        assert!((rigid.median_translation - 0.075).abs() < 1e-6);
        assert!(coverage.explained[0] > 0.5 && coverage.explained[0] <= 1.0);
        assert_eq!(coverage.states.len(), 8);
        // The shifts lie along one line in state space: the first component orders them.
        let pcs: Vec<f64> = coverage.states[..4].iter().map(|s| s.pc[0]).collect();
        let rising = pcs.windows(2).all(|w| w[1] > w[0]);
        let falling = pcs.windows(2).all(|w| w[1] < w[0]);
        assert!(rising || falling, "{pcs:?}");
    }
}
