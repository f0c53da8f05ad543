//! A state against the source, split into a rigid part and the rest: the
//! least-squares rotation and translation (Kabsch) that best carry the
//! source onto the state, and the RMS of what they leave.

use deformgen_warp_math::kabsch;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The rigid part of a state's change and its non-rigid residual.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidSplit {
    /// Angle of the best rotation (degrees).
    pub rotation_deg: f64,
    /// Length of the best translation, centroid to centroid (metres).
    pub translation: f64,
    /// RMS distance the rigid part carries each particle (metres): unlike the
    /// angle, small for a turn about the long axis of a thin rope.
    pub rigid_rms: f64,
    /// RMS distance between the state and the rigidly moved source (metres).
    pub residual_rms: f64,
}

fn vector(p: &[f32; 3]) -> Vector3<f64> {
    Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)
}

/// Splits the change from `source` to `state` (same particles, same order).
pub fn split(source: &[[f32; 3]], state: &[[f32; 3]]) -> RigidSplit {
    let from: Vec<Vector3<f64>> = source.iter().map(vector).collect();
    let to: Vec<Vector3<f64>> = state.iter().map(vector).collect();
    let (rotation, translation) = kabsch(&from, &to);
    let n = from.len().max(1) as f64;
    let centroid = |points: &[Vector3<f64>]| points.iter().sum::<Vector3<f64>>() / n;
    let cos = ((rotation.matrix().trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    let (mut squared, mut carried) = (0.0, 0.0);
    for (s, t) in from.iter().zip(&to) {
        let moved = rotation * s + translation;
        squared += (moved - t).norm_squared();
        carried += (moved - s).norm_squared();
    }
    RigidSplit {
        rotation_deg: cos.acos().to_degrees(),
        translation: (centroid(&to) - centroid(&from)).norm(),
        rigid_rms: (carried / n).sqrt(),
        residual_rms: (squared / n).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud() -> Vec<[f32; 3]> {
        (0..50)
            .map(|k| {
                let t = k as f32 * 0.37;
                [t.sin() * 0.1, (t * 1.3).cos() * 0.05, (k % 7) as f32 * 0.01]
            })
            .collect()
    }

    #[test]
    fn a_rigid_move_has_no_residual_and_its_angle_and_shift_are_recovered() {
        let source = cloud();
        let (sin, cos) = 30f32.to_radians().sin_cos();
        let moved: Vec<[f32; 3]> = source
            .iter()
            .map(|p| {
                [
                    cos * p[0] - sin * p[1] + 0.1,
                    sin * p[0] + cos * p[1],
                    p[2] + 0.05,
                ]
            })
            .collect();
        let split = split(&source, &moved);
        assert!((split.rotation_deg - 30.0).abs() < 1e-3, "{split:?}");
        assert!(split.residual_rms < 1e-6, "{split:?}");
        let carried = (source.iter().zip(&moved))
            .map(|(a, b)| (0..3).map(|k| ((a[k] - b[k]) as f64).powi(2)).sum::<f64>())
            .sum::<f64>()
            / source.len() as f64;
        assert!((split.rigid_rms - carried.sqrt()).abs() < 1e-6, "{split:?}");
        let bent: Vec<[f32; 3]> = moved
            .iter()
            .map(|p| [p[0], p[1], p[2] + 0.02 * p[0] * p[0] * 100.0])
            .collect();
        assert!(super::split(&source, &bent).residual_rms > 1e-3);
    }
}
