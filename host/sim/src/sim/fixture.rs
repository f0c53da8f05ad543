//! Fixture geometry, designed from physics.md's facts (the meshes are not
//! public): the rope clip, a channel along its y axis, and the toy's open
//! container. Each is a compound of boxes in its own frame (origin at the
//! centre of its footprint on the table, z up), placed by a position and a
//! turn about z.

use glam::{Quat, Vec3};
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;
use serde::{Deserialize, Serialize};

/// An oriented box: centre, half extents along its own axes, and its turn about z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrientedBox {
    /// Centre (metres).
    pub centre: [f32; 3],
    /// Half extents along the box's own axes (metres).
    pub half_extents: [f32; 3],
    /// Turn about z (degrees).
    pub yaw_deg: f32,
}

impl OrientedBox {
    /// The smallest box with a vertical axis around `points`: the
    /// minimum-area rectangle of their footprint's convex hull (one side on a
    /// hull edge) and their height range. For points of a compound of boxes
    /// standing on the table, this is the minimal oriented bounding box.
    pub fn around(points: &[Vec3]) -> Option<Self> {
        let footprint: Vec<glam::Vec2> = points.iter().map(|p| p.truncate()).collect();
        let hull = crate::sim::hull::convex_hull(&footprint);
        let (lo_z, hi_z) = points.iter().fold((f32::MAX, f32::MIN), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        });
        let mut best: Option<(f32, Self)> = None;
        for k in 0..hull.len() {
            let edge = hull[(k + 1) % hull.len()] - hull[k];
            if edge.length_squared() == 0.0 {
                continue;
            }
            let yaw = edge.y.atan2(edge.x);
            let (u, v) = (
                glam::Vec2::from_angle(yaw),
                glam::Vec2::from_angle(yaw).perp(),
            );
            let (mut lo, mut hi) = (glam::Vec2::splat(f32::MAX), glam::Vec2::splat(f32::MIN));
            for p in &hull {
                let local = glam::Vec2::new(p.dot(u), p.dot(v));
                (lo, hi) = (lo.min(local), hi.max(local));
            }
            let area = (hi - lo).x * (hi - lo).y;
            if best.as_ref().is_none_or(|(a, _)| area < *a - 1e-12) {
                let mid = 0.5 * (lo + hi);
                let centre = u * mid.x + v * mid.y;
                let half = 0.5 * (hi - lo);
                best = Some((
                    area,
                    Self {
                        centre: [centre.x, centre.y, 0.5 * (lo_z + hi_z)],
                        half_extents: [half.x, half.y, 0.5 * (hi_z - lo_z)],
                        yaw_deg: yaw.to_degrees(),
                    },
                ));
            }
        }
        best.map(|(_, b)| b)
    }

    /// Whether `p` lies inside the box scaled by `scale` about its centre.
    pub fn contains(&self, p: Vec3, scale: f32) -> bool {
        let local =
            Quat::from_rotation_z(-self.yaw_deg.to_radians()) * (p - Vec3::from(self.centre));
        (local.abs() - Vec3::from(self.half_extents) * scale).max_element() <= 0.0
    }
}

/// A fixture's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FixtureShape {
    /// Two posts: an open-top channel along y the rope is pressed into.
    Clip {
        /// Clear width between the posts (metres).
        inner_width: f32,
        /// Height of the posts (metres).
        height: f32,
        /// Length of the channel along y (metres).
        length: f32,
        /// Thickness of the posts (metres).
        wall: f32,
    },
    /// An open box: a floor and four walls.
    Container {
        /// Outer extent in x, y and z (metres).
        size: [f32; 3],
        /// Thickness of floor and walls (metres).
        wall: f32,
    },
}

/// A fixture as a task places it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixtureSpec {
    /// Name, for messages.
    pub name: String,
    /// Its shape.
    pub shape: FixtureShape,
    /// Centre of its footprint (metres).
    pub position: [f32; 3],
    /// Turn about z (degrees).
    #[serde(default)]
    pub yaw_deg: f32,
}

/// A box part: centre and half extents, in the fixture frame.
fn part(centre: [f32; 3], half: [f32; 3]) -> (Pose, SharedShape) {
    (
        Pose::from_translation(Vec3::from(centre)),
        SharedShape::cuboid(half[0], half[1], half[2]),
    )
}

impl FixtureSpec {
    /// The clip of the paper's rope task: a 3.5 cm wide channel between 3 cm
    /// posts, along y around the success box at (0.62, 0.05, 0), turned -2 degrees.
    pub fn paper_clip() -> Self {
        Self {
            name: "clip".into(),
            shape: FixtureShape::Clip {
                inner_width: 0.035,
                height: 0.03,
                length: 0.035,
                wall: 0.005,
            },
            position: [0.62, 0.05, 0.0],
            yaw_deg: -2.0,
        }
    }

    /// The toy task's open box: 27 x 20 cm, 13 cm deep, at (0.45, 0.18, 0).
    pub fn paper_container() -> Self {
        Self {
            name: "container".into(),
            shape: FixtureShape::Container {
                size: [0.27, 0.20, 0.13],
                wall: 0.005,
            },
            position: [0.45, 0.18, 0.0],
            yaw_deg: 0.0,
        }
    }

    /// The fixture's boxes in the world: each pose and its half extents.
    pub fn boxes(&self) -> Vec<(Pose, Vec3)> {
        let placed = self.pose();
        self.parts()
            .into_iter()
            .filter_map(|(pose, shape)| {
                let half = shape.as_cuboid()?.half_extents;
                Some((placed * pose, half))
            })
            .collect()
    }

    /// The corners of every box of the fixture, in the world: its mesh's vertices.
    pub fn vertices(&self) -> Vec<Vec3> {
        self.boxes()
            .into_iter()
            .flat_map(|(pose, half)| {
                (0..8).map(move |c| {
                    let sign = Vec3::new(
                        if c & 1 == 0 { -1.0 } else { 1.0 },
                        if c & 2 == 0 { -1.0 } else { 1.0 },
                        if c & 4 == 0 { -1.0 } else { 1.0 },
                    );
                    pose.transform_point(sign * half)
                })
            })
            .collect()
    }

    /// Where the fixture stands.
    pub fn pose(&self) -> Pose {
        Pose::from_parts(
            Vec3::from(self.position),
            Quat::from_rotation_z(self.yaw_deg.to_radians()),
        )
    }

    /// The parts of the shape, in the fixture frame.
    fn parts(&self) -> Vec<(Pose, SharedShape)> {
        match self.shape {
            FixtureShape::Clip {
                inner_width,
                height,
                length,
                wall,
            } => {
                let post_x = 0.5 * (inner_width + wall);
                let post = [0.5 * wall, 0.5 * length, 0.5 * height];
                vec![
                    part([-post_x, 0.0, post[2]], post),
                    part([post_x, 0.0, post[2]], post),
                ]
            }
            FixtureShape::Container {
                size: [sx, sy, sz],
                wall,
            } => {
                let (hx, hy, hz) = (0.5 * sx, 0.5 * sy, 0.5 * sz);
                let half_wall = 0.5 * wall;
                vec![
                    part([0.0, 0.0, half_wall], [hx, hy, half_wall]),
                    part([hx - half_wall, 0.0, hz], [half_wall, hy, hz]),
                    part([-hx + half_wall, 0.0, hz], [half_wall, hy, hz]),
                    part([0.0, hy - half_wall, hz], [hx, half_wall, hz]),
                    part([0.0, -hy + half_wall, hz], [hx, half_wall, hz]),
                ]
            }
        }
    }

    /// The shape, in the fixture frame, for [`super::rigid_world::RigidWorld::add_fixture`].
    pub fn collider_shape(&self) -> SharedShape {
        SharedShape::compound(self.parts())
    }

    /// The fixture's minimal oriented bounding box (its boxes are aligned
    /// with its frame, so its local bounding box is the minimal one).
    pub fn bounding_box(&self) -> OrientedBox {
        let aabb = self.collider_shape().compute_local_aabb();
        let centre = self.pose().transform_point(0.5 * (aabb.mins + aabb.maxs));
        OrientedBox {
            centre: centre.to_array(),
            half_extents: (0.5 * (aabb.maxs - aabb.mins)).to_array(),
            yaw_deg: self.yaw_deg,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_clip_and_the_container_are_open_channels() {
        let clip = FixtureSpec::paper_clip();
        let (shape, pose) = (clip.collider_shape(), clip.pose());
        let centre = Vec3::new(0.62, 0.05, 0.015);
        assert!(!shape.contains_point(&pose, centre), "the channel is clear");
        let post = pose.transform_point(Vec3::new(0.0175 + 0.0025, 0.0, 0.015));
        assert!(shape.contains_point(&pose, post), "a post stands beside it");
        let above = pose.transform_point(Vec3::new(0.0175 + 0.0025, 0.0, 0.0325));
        assert!(!shape.contains_point(&pose, above), "the posts end at 3 cm");

        let container = FixtureSpec::paper_container();
        let (shape, pose) = (container.collider_shape(), container.pose());
        assert!(
            !shape.contains_point(&pose, Vec3::new(0.45, 0.18, 0.07)),
            "open inside"
        );
        assert!(
            shape.contains_point(&pose, Vec3::new(0.45, 0.18, 0.002)),
            "a floor"
        );
        assert!(
            shape.contains_point(&pose, Vec3::new(0.45 + 0.133, 0.18, 0.07)),
            "a wall"
        );
        let obb = container.bounding_box();
        assert!(
            (Vec3::from(obb.half_extents) - Vec3::new(0.135, 0.10, 0.065)).length() < 1e-6,
            "{obb:?}"
        );
        assert!(
            (Vec3::from(obb.centre) - Vec3::new(0.45, 0.18, 0.065)).length() < 1e-6,
            "{obb:?}"
        );
    }
}
