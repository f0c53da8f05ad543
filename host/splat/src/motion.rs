//! Gaussians carried by a simulated object's particles, frame to frame, as
//! PhysTwin moves its Gaussians (`interpolate_motions` in its
//! `gaussian_splatting/dynamic_utils.py`, the path its trainer and
//! interactive renderer take):
//!
//! - each particle is a bone; its rotation over the frame is the rotation
//!   nearest (by SVD, a reflection turned back) to the map of its K = 16
//!   nearest particles' offsets before onto their offsets now; a bone whose
//!   neighbours' offsets span less than a plane keeps no rotation;
//! - each Gaussian moves by the blend of its K = 16 nearest bones' rigid
//!   motions, weighted by 1 / (distance + 1e-6) normalised, and turns by
//!   their rotations' quaternions blended the same way (normalised),
//!   composed before its own.
//!
//! Both neighbour lists are found once, at the first frame; the weights are
//! recomputed every frame from the Gaussians' and bones' positions.
//! (PhysTwin's rank-1 rule, which turns such a bone's first axis onto its
//! neighbours' one line, is not followed: such a bone keeps no rotation.)

use glam::{Mat3, Quat, Vec3};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Matrix3;
use rayon::prelude::*;
use std::num::NonZeroUsize;

use crate::gaussians::Gaussians;

/// Neighbours per bone, and bones per Gaussian.
pub const K: usize = 16;
/// Added to distances before they are inverted.
const DISTANCE_FLOOR: f32 = 1e-6;
/// A singular value under this share of the largest counts as zero.
const RANK_TOLERANCE: f32 = 1e-6;

/// Why Gaussians cannot be bound to particles.
#[derive(Debug, thiserror::Error)]
pub enum BindError {
    /// Too few particles for the neighbour lists.
    #[error("{found} particles: binding Gaussians needs at least {} (each particle's {K} neighbours and itself)", K + 1)]
    TooFewParticles {
        /// Particles given.
        found: usize,
    },
    /// A position is not finite.
    #[error("a particle or Gaussian position is not a finite number")]
    NotFinite,
}

/// Which particles carry which Gaussians, found at the first frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Binding {
    /// Each particle's K nearest other particles.
    neighbours: Vec<[u32; K]>,
    /// Each Gaussian's K nearest particles.
    bones: Vec<[u32; K]>,
}

/// The indices of the `count` nearest of `tree`'s points to `point`,
/// nearest first (ties in index order), without `skip`.
fn nearest(tree: &ImmutableKdTree<f32, 3>, point: Vec3, skip: Option<usize>) -> [u32; K] {
    let ask = NonZeroUsize::new(K + usize::from(skip.is_some())).expect("K is not zero");
    let mut found: Vec<(f32, u32)> = tree
        .query(&point.to_array())
        .nearest_n::<SquaredEuclidean<f32>>(ask)
        .execute()
        .into_iter()
        .map(|hit| (hit.distance, hit.item))
        .filter(|&(_, item)| Some(item as usize) != skip)
        .collect();
    found.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut out = [0u32; K];
    for (slot, (_, item)) in out.iter_mut().zip(found) {
        *slot = item;
    }
    out
}

impl Binding {
    /// Binds Gaussians at `gaussians` to particles at `particles`, both at
    /// the first frame.
    pub fn new(particles: &[Vec3], gaussians: &[Vec3]) -> Result<Self, BindError> {
        if particles.len() <= K {
            return Err(BindError::TooFewParticles {
                found: particles.len(),
            });
        }
        if particles.iter().chain(gaussians).any(|p| !p.is_finite()) {
            return Err(BindError::NotFinite);
        }
        let points: Vec<[f32; 3]> = particles.iter().map(|p| p.to_array()).collect();
        let tree =
            ImmutableKdTree::<f32, 3>::new_from_slice(&points).map_err(|_| BindError::NotFinite)?;
        let neighbours = particles
            .par_iter()
            .enumerate()
            .map(|(i, &p)| nearest(&tree, p, Some(i)))
            .collect();
        let bones = gaussians
            .par_iter()
            .map(|&g| nearest(&tree, g, None))
            .collect();
        Ok(Self { neighbours, bones })
    }

    /// How many Gaussians are bound.
    pub fn gaussians(&self) -> usize {
        self.bones.len()
    }

    /// Each particle's rotation from `before` to `now`.
    pub fn bone_rotations(&self, before: &[Vec3], now: &[Vec3]) -> Vec<Mat3> {
        self.neighbours
            .par_iter()
            .enumerate()
            .map(|(i, adjacent)| {
                let mut f = Matrix3::<f32>::zeros();
                for &j in adjacent {
                    let j = j as usize;
                    let old = before[j] - before[i];
                    let new = now[j] - now[i];
                    f += nalgebra::Vector3::new(new.x, new.y, new.z)
                        * nalgebra::Vector3::new(old.x, old.y, old.z).transpose();
                }
                nearest_rotation(&f)
            })
            .collect()
    }

    /// Moves the bound `gaussians` (positions and rotations) by the
    /// particles' motion from `before` to `now`.
    ///
    /// # Panics
    /// If `gaussians` or the particle slices are not the sizes bound.
    pub fn advance(&self, before: &[Vec3], now: &[Vec3], gaussians: &mut Gaussians) {
        assert_eq!(
            gaussians.len(),
            self.bones.len(),
            "other Gaussians than bound"
        );
        assert_eq!(
            before.len(),
            self.neighbours.len(),
            "other particles than bound"
        );
        assert_eq!(
            now.len(),
            before.len(),
            "the frames hold other particle counts"
        );
        let rotations = self.bone_rotations(before, now);
        let quaternions: Vec<Quat> = rotations
            .iter()
            .map(|r| {
                let q = Quat::from_mat3(r).normalize();
                if q.w < 0.0 { -q } else { q }
            })
            .collect();
        let moved: Vec<(Vec3, Quat)> = self
            .bones
            .par_iter()
            .zip(&gaussians.positions)
            .zip(&gaussians.rotations)
            .map(|((bones, &x), &own)| {
                let weights =
                    bones.map(|b| 1.0 / ((x - before[b as usize]).length() + DISTANCE_FLOOR));
                let total: f32 = weights.iter().sum();
                let mut position = Vec3::ZERO;
                let mut turn = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                for (&b, w) in bones.iter().zip(weights) {
                    let b = b as usize;
                    let w = w / total;
                    let carried = rotations[b] * (x - before[b]) + now[b];
                    position += w * carried;
                    turn += quaternions[b] * w;
                }
                (position, (turn.normalize() * own).normalize())
            })
            .collect();
        for (i, (position, rotation)) in moved.into_iter().enumerate() {
            gaussians.positions[i] = position;
            gaussians.rotations[i] = rotation;
        }
    }
}

/// The rotation nearest to `f` (U diag(1, 1, det) V^T of its SVD), or
/// none when `f` has rank under 2.
fn nearest_rotation(f: &Matrix3<f32>) -> Mat3 {
    let svd = f.svd(true, true);
    let (Some(u), Some(v_t)) = (svd.u, svd.v_t) else {
        return Mat3::IDENTITY;
    };
    let s = svd.singular_values;
    let largest = s.max();
    let rank = s.iter().filter(|&&v| v > RANK_TOLERANCE * largest).count();
    if largest <= 0.0 || rank < 2 {
        return Mat3::IDENTITY;
    }
    let mut d = Matrix3::<f32>::identity();
    if (u * v_t).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = u * d * v_t;
    Mat3::from_cols_slice(r.as_slice())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::scene;

    fn particles() -> Vec<Vec3> {
        let mut out = Vec::new();
        for i in 0..6 {
            for j in 0..5 {
                for k in 0..4 {
                    out.push(Vec3::new(i as f32, j as f32 * 0.9, k as f32 * 1.1) * 0.02);
                }
            }
        }
        out
    }

    #[test]
    fn a_rigid_motion_of_the_particles_moves_every_gaussian_by_it() {
        let before = particles();
        let mut g = scene(400, 1, Vec3::new(0.05, 0.04, 0.03), 3);
        for p in &mut g.positions {
            *p += Vec3::new(0.05, 0.04, 0.03);
        }
        let binding = Binding::new(&before, &g.positions).unwrap();
        let turn = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.5);
        let shift = Vec3::new(0.1, -0.3, 0.2);
        let now: Vec<Vec3> = before.iter().map(|&p| turn * p + shift).collect();
        let original = g.clone();
        binding.advance(&before, &now, &mut g);
        for i in 0..g.len() {
            let want = turn * original.positions[i] + shift;
            assert!(
                (g.positions[i] - want).length() < 1e-5,
                "Gaussian {i}: {} off",
                (g.positions[i] - want).length()
            );
            let rotation = turn * original.rotations[i];
            assert!(
                g.rotations[i].dot(rotation).abs() > 1.0 - 1e-6,
                "Gaussian {i} turned otherwise"
            );
        }
        for r in binding.bone_rotations(&before, &now) {
            assert!(r.abs_diff_eq(Mat3::from_quat(turn), 1e-5));
        }
    }

    #[test]
    fn particles_standing_still_leave_the_gaussians_where_they_are() {
        let at = particles();
        let mut g = scene(50, 0, Vec3::splat(0.04), 5);
        let binding = Binding::new(&at, &g.positions).unwrap();
        let original = g.clone();
        binding.advance(&at, &at, &mut g);
        for i in 0..g.len() {
            assert!((g.positions[i] - original.positions[i]).length() < 1e-6);
            assert!(g.rotations[i].dot(original.rotations[i]).abs() > 1.0 - 1e-6);
        }
        assert!(matches!(
            Binding::new(&at[..K], &g.positions),
            Err(BindError::TooFewParticles { found: 16 })
        ));
    }

    #[test]
    fn an_object_moved_looks_as_the_object_seen_from_the_camera_moved_back() {
        use crate::camera::Camera;
        use glam::Affine3A;
        let before = particles();
        let mut g = scene(300, 0, Vec3::new(0.05, 0.04, 0.03), 9);
        for p in &mut g.positions {
            *p += Vec3::new(0.05, 0.04, 0.03);
        }
        let original = g.clone();
        let binding = Binding::new(&before, &g.positions).unwrap();
        let motion = Affine3A::from_rotation_translation(
            Quat::from_euler(glam::EulerRot::XYZ, 0.2, 0.1, -0.3),
            Vec3::new(0.02, -0.01, 0.015),
        );
        let now: Vec<Vec3> = before.iter().map(|&p| motion.transform_point3(p)).collect();
        binding.advance(&before, &now, &mut g);
        let camera = Camera::looking_at(
            Vec3::new(0.05, -0.3, 0.2),
            Vec3::new(0.05, 0.04, 0.03),
            Vec3::Z,
            150.0,
            96,
            64,
        );
        let (off, lit, all) = crate::moved_view::channels_off(&g, &original, &camera, motion);
        assert!(lit > all / 10, "the object is not in view");
        assert!(off * 1000 <= all, "{off} of {all} channels differ");
    }
}
