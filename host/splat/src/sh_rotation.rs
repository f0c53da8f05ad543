//! Spherical-harmonic colour turned with the Gaussian it belongs to: the
//! coefficients c' for which the colour seen along R d is the colour the
//! coefficients c gave along d. Each degree's coefficients mix only among
//! themselves; the matrix for degree l is found by sampling the basis at
//! 2l + 1 fixed directions, B c' = B_R c with B_R the basis at R^T d_k, so
//! c' = B^-1 B_R c, exact for any rotation since the degree-l functions
//! are closed under rotations.

use glam::{Mat3, Vec3};
use nalgebra::DMatrix;

use crate::gaussians::coefficients;
use crate::sh::basis;

/// The sampled basis each rotation of coefficients up to a degree solves
/// against: per degree l, B^-1 with B the degree-l basis at 2l + 1 fixed
/// directions. It does not depend on the rotation, so it is found once.
#[derive(Clone, Debug, PartialEq)]
pub struct ShSampling {
    inverses: Vec<DMatrix<f64>>,
    degree: usize,
}

/// Turns coefficients of one colour function by a rotation.
#[derive(Clone, Debug)]
pub struct ShRotation {
    /// Per degree 1..=degree, the (2l + 1)^2 matrix mapping c to c'.
    blocks: Vec<DMatrix<f32>>,
    degree: usize,
}

/// Directions in general position, 7 of them (enough for degree 3).
fn samples() -> [Vec3; 7] {
    [
        Vec3::new(0.31, 0.52, 0.79),
        Vec3::new(-0.64, 0.21, 0.73),
        Vec3::new(0.12, -0.91, 0.38),
        Vec3::new(0.83, -0.27, -0.48),
        Vec3::new(-0.42, -0.58, -0.69),
        Vec3::new(0.57, 0.76, -0.31),
        Vec3::new(-0.88, 0.44, -0.17),
    ]
    .map(Vec3::normalize)
}

/// The degree-`l` basis at the first 2l + 1 sample directions, each turned
/// by `turn`: row k holds the functions at turn d_k.
fn sampled(l: usize, turn: Mat3) -> DMatrix<f64> {
    let n = 2 * l + 1;
    let mut out = DMatrix::zeros(n, n);
    for (k, d) in samples()[..n].iter().enumerate() {
        let mut all = [0.0f32; 16];
        basis(l, turn * *d, &mut all);
        for m in 0..n {
            out[(k, m)] = all[l * l + m] as f64;
        }
    }
    out
}

impl ShSampling {
    /// The sampling for coefficients up to degree `degree`.
    pub fn new(degree: usize) -> Self {
        let inverses = (1..=degree)
            .map(|l| {
                sampled(l, Mat3::IDENTITY)
                    .try_inverse()
                    .expect("the sample directions are in general position")
            })
            .collect();
        Self { inverses, degree }
    }
}

impl ShRotation {
    /// The turn by `rotation` of coefficients up to `sampling`'s degree.
    pub fn new(rotation: Mat3, sampling: &ShSampling) -> Self {
        let inverse = rotation.transpose();
        let blocks = sampling
            .inverses
            .iter()
            .zip(1..)
            .map(|(inverse_b, l)| (inverse_b * sampled(l, inverse)).map(|v| v as f32))
            .collect();
        Self {
            blocks,
            degree: sampling.degree,
        }
    }

    /// Turns `sh` (coefficient by coefficient, RGB) in place.
    ///
    /// # Panics
    /// If `sh` is not of this rotation's degree.
    pub fn apply(&self, sh: &mut [f32]) {
        assert_eq!(
            sh.len(),
            3 * coefficients(self.degree),
            "SH of another degree"
        );
        for (block, l) in self.blocks.iter().zip(1..) {
            let n = 2 * l + 1;
            let first = l * l;
            for channel in 0..3 {
                // At most 2 x 3 + 1 coefficients a degree.
                let mut c = [0.0f32; 7];
                for (m, value) in c.iter_mut().take(n).enumerate() {
                    *value = sh[3 * (first + m) + channel];
                }
                for row in 0..n {
                    let turned: f32 = (0..n).map(|m| block[(row, m)] * c[m]).sum();
                    sh[3 * (first + row) + channel] = turned;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sh::colour;
    use glam::Quat;

    #[test]
    fn turned_coefficients_seen_along_the_turned_direction_give_the_same_colour() {
        let rotation = Mat3::from_quat(Quat::from_euler(glam::EulerRot::ZXY, 0.7, -1.1, 2.3));
        let sh: Vec<f32> = (0..48)
            .map(|i| ((i * 37 % 17) as f32 - 8.0) * 0.05)
            .collect();
        let mut turned = sh.clone();
        ShRotation::new(rotation, &ShSampling::new(3)).apply(&mut turned);
        for i in 0..50 {
            let t = i as f32 * 0.37;
            let d = Vec3::new(t.sin() * (2.0 * t).cos(), t.cos(), (t * 1.3).sin()).normalize();
            let before = colour(3, &sh, d);
            let after = colour(3, &turned, rotation * d);
            for c in 0..3 {
                assert!(
                    (before[c] - after[c]).abs() < 1e-4,
                    "{d}: {before:?} against {after:?}"
                );
            }
        }
        // Degree 0 does not turn, and the identity changes nothing.
        let mut same = sh.clone();
        ShRotation::new(Mat3::IDENTITY, &ShSampling::new(3)).apply(&mut same);
        for (a, b) in same.iter().zip(&sh) {
            assert!((a - b).abs() < 1e-5);
        }
        assert_eq!(turned[..3], sh[..3]);
    }
}
