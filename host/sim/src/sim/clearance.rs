//! Contact queries a particle can skip: a collider that stays put during a
//! frame and is made of convex parts is at least as far from a particle as
//! it was when measured, less how far the particle has moved since, so
//! until the particle has moved as far as it stood from the margin its
//! contact query would find nothing.

use glam::Vec3;
use rapier3d::math::Pose;

use super::rigid_world::FrameMotion;

/// Kept between a particle's distance from a collider and its margin before
/// a query is skipped (metres): far above the distance's rounding error.
const SLACK: f32 = 1e-4;

/// How far a particle stands from a collider that stays put, as last
/// measured in the frame.
#[derive(Clone, Copy)]
pub enum Clearance {
    /// Not measured yet this frame.
    Unmeasured,
    /// Clear of the margin while within `reach` of `anchor`.
    Clear {
        /// Where the particle was measured.
        anchor: Vec3,
        /// Its distance from the collider there, less the margin and [`SLACK`].
        reach: f32,
    },
    /// Found within reach of the margin: queried every sub-step.
    Near,
}

impl Clearance {
    /// Whether a particle at `x` is sure to stand outside the margin of
    /// collider `k` of `frame` (at `pose`, which must not change in the
    /// frame): measured again, and updated, once `x` has left the reach of
    /// the last measurement.
    #[inline]
    pub fn holds(&mut self, frame: &FrameMotion, k: usize, pose: &Pose, x: Vec3) -> bool {
        match *self {
            Clearance::Near => false,
            Clearance::Clear { anchor, reach } if (x - anchor).length_squared() < reach * reach => {
                true
            }
            Clearance::Clear { .. } | Clearance::Unmeasured => {
                let margin = frame.collider(k).material.margin;
                let reach = frame.solid_distance(k, pose, x) - margin - SLACK;
                *self = if reach > 0.0 {
                    Clearance::Clear { anchor: x, reach }
                } else {
                    Clearance::Near
                };
                reach > 0.0
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::ParticleState;
    use crate::sim::fixture::FixtureSpec;
    use crate::sim::material::ContactMaterial;
    use crate::sim::rigid_world::{RigidWorld, TableSpec};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    /// Points near the container's walls, floor and corners (inside a wall
    /// too), each measured once and then moved up to 2 cm: wherever the
    /// clearance says clear, the contact query finds nothing within the
    /// margin.
    #[test]
    fn a_skipped_contact_query_would_have_found_nothing() {
        let container = FixtureSpec::paper_container();
        let mut world = RigidWorld::new(&TableSpec::default());
        world
            .add_fixture(
                "container",
                container.collider_shape(),
                container.pose(),
                ContactMaterial::FIXTURE,
            )
            .unwrap();
        let state = ParticleState {
            x: vec![Vec3::ZERO],
            v: vec![Vec3::ZERO],
        };
        let frame = world.frame_motion(&state, 1.0 / 30.0);
        assert!(frame.collider(0).distance_bounds_contact);
        let mut poses = Vec::new();
        frame.body_poses_into(1.0, &mut poses);
        let margin = ContactMaterial::FIXTURE.margin;
        let corners = container.vertices();
        let mut rng = StdRng::seed_from_u64(3);
        let mut around = |centre: Vec3, spread: f32| {
            centre
                + Vec3::new(
                    rng.random_range(-spread..spread),
                    rng.random_range(-spread..spread),
                    rng.random_range(-spread..spread),
                )
        };
        let (mut skipped, mut queried) = (0, 0);
        for trial in 0..20_000 {
            let anchor = around(corners[trial % corners.len()], 0.03);
            let mut clearance = Clearance::Unmeasured;
            clearance.holds(&frame, 0, &poses[0], anchor);
            let x = around(anchor, 0.02);
            if clearance.holds(&frame, 0, &poses[0], x) {
                skipped += 1;
                let found = frame.contact(0, &poses[0], x);
                assert!(
                    found.is_none_or(|c| c.distance >= margin),
                    "{x:?} (measured at {anchor:?}) was skipped, but touches: {found:?}"
                );
            } else {
                queried += 1;
            }
        }
        assert!(
            skipped > 1000 && queried > 1000,
            "{skipped} skipped, {queried} queried"
        );
    }
}
