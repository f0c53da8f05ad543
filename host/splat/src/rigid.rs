//! Gaussians of rigid parts (robot links, fixtures, a static background):
//! each Gaussian belongs to one part and is kept in that part's own frame;
//! a frame poses every part by its transform, which moves the Gaussian's
//! centre, turns its axes and turns its SH colour with it.

use glam::{Affine3A, Mat3, Quat};

use crate::gaussians::Gaussians;
use crate::sh_rotation::{ShRotation, ShSampling};

/// Gaussians assigned once to rigid parts.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidParts {
    /// The Gaussians, each in its part's frame.
    pub local: Gaussians,
    /// The part of each Gaussian.
    pub part: Vec<u32>,
    /// How many parts.
    pub parts: usize,
    /// What turning their SH solves against, found once.
    sampling: ShSampling,
}

/// Why parts cannot be posed.
#[derive(Debug, thiserror::Error)]
pub enum PoseError {
    /// Another number of poses than parts.
    #[error("{found} poses for {expected} rigid parts")]
    Count {
        /// Poses given.
        found: usize,
        /// Parts.
        expected: usize,
    },
}

impl RigidParts {
    /// The Gaussians of `parts` (each in its part's frame), in order.
    pub fn new(parts: &[Gaussians]) -> Self {
        let degree = parts.iter().map(|p| p.degree).max().unwrap_or(0);
        let mut local = Gaussians::new(degree);
        let mut part = Vec::new();
        for (i, p) in parts.iter().enumerate() {
            local.extend(p);
            part.extend(std::iter::repeat_n(i as u32, p.len()));
        }
        Self {
            sampling: ShSampling::new(local.degree),
            local,
            part,
            parts: parts.len(),
        }
    }

    /// The Gaussians in the world with part i at `poses[i]` (rigid:
    /// rotation and translation).
    pub fn posed(&self, poses: &[Affine3A]) -> Result<Gaussians, PoseError> {
        if poses.len() != self.parts {
            return Err(PoseError::Count {
                found: poses.len(),
                expected: self.parts,
            });
        }
        let turns: Vec<(Quat, Option<ShRotation>)> = poses
            .iter()
            .map(|pose| {
                let rotation = Mat3::from(pose.matrix3);
                let sh = (self.local.degree > 0).then(|| ShRotation::new(rotation, &self.sampling));
                (Quat::from_mat3(&rotation).normalize(), sh)
            })
            .collect();
        let mut out = self.local.clone();
        let stride = out.sh_stride();
        for (i, &p) in self.part.iter().enumerate() {
            let (turn, sh) = &turns[p as usize];
            out.positions[i] = poses[p as usize].transform_point3(out.positions[i]);
            out.rotations[i] = (*turn * out.rotations[i]).normalize();
            if let Some(sh) = sh {
                sh.apply(&mut out.sh[i * stride..(i + 1) * stride]);
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::Camera;
    use crate::moved_view::channels_off;
    use crate::synthetic::scene;
    use glam::Vec3;

    #[test]
    fn a_posed_part_looks_as_the_part_seen_from_the_camera_moved_back() {
        let link = scene(400, 3, Vec3::new(0.05, 0.04, 0.08), 11);
        let parts = RigidParts::new(std::slice::from_ref(&link));
        let pose = Affine3A::from_rotation_translation(
            Quat::from_euler(glam::EulerRot::XYZ, 0.4, -0.6, 1.1),
            Vec3::new(0.03, -0.02, 0.05),
        );
        let posed = parts.posed(&[pose]).unwrap();
        let camera = Camera::looking_at(
            Vec3::new(0.1, -0.45, 0.25),
            Vec3::ZERO,
            Vec3::Z,
            160.0,
            96,
            64,
        );
        let (off, lit, all) = channels_off(&posed, &link, &camera, pose);
        assert!(lit > all / 10, "the part is not in view");
        assert!(
            off * 1000 <= all,
            "{off} of {all} channels differ (SH degree 3)"
        );
        // Without turning the SH, the view-dependent colour would differ.
        let mut unturned = posed.clone();
        unturned.sh = link.sh.clone();
        let (off, _, all) = channels_off(&unturned, &link, &camera, pose);
        assert!(
            off * 100 > all,
            "the SH turn made no difference: a weak test"
        );
        assert!(matches!(
            parts.posed(&[]),
            Err(PoseError::Count {
                found: 0,
                expected: 1
            })
        ));
    }
}
