//! The rigid world, in rapier3d: the table, fixed fixtures (the rope clip, the
//! toy container) and kinematic colliders (the gripper fingers). The host moves
//! kinematic colliders by giving each a target pose for the end of the next
//! frame; the integrators interpolate it over their sub-steps.

use glam::Vec3;
use rapier3d::geometry::{Collider, ColliderBuilder, ColliderHandle, ColliderSet, SharedShape};
use rapier3d::math::Pose;
use rapier3d::parry::bounding_volume::{Aabb, BoundingVolume};
use rapier3d::prelude::{RigidBodyBuilder, RigidBodyHandle, RigidBodySet};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::body::ParticleState;
use super::material::ContactMaterial;

/// Particles further than this from a collider are not tested against it (metres).
pub const QUERY_DISTANCE: f32 = 0.02;

/// Most colliders particles can touch (one bit each in a per-particle mask).
pub const MAX_CONTACT_COLLIDERS: usize = 32;

/// Why the rigid world refused a change.
#[derive(Debug, Error, PartialEq)]
pub enum RigidWorldError {
    /// The world already holds the most colliders particles can touch.
    #[error(
        "the world already has {MAX_CONTACT_COLLIDERS} colliders, the most particles can touch"
    )]
    TooManyColliders,
    /// A pose is not finite.
    #[error("the pose given for collider `{name}` is not finite")]
    NonFinitePose {
        /// The collider.
        name: String,
    },
    /// The collider is fixed and cannot be moved.
    #[error("collider `{name}` is a fixed fixture and cannot be moved")]
    NotKinematic {
        /// The collider.
        name: String,
    },
    /// A contact material is out of range.
    #[error("collider `{name}`: {field} is {value}, but it must be finite and not negative")]
    BadMaterial {
        /// The collider.
        name: String,
        /// The field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
}

/// The table: a slab whose top face is the ground plane of the particles.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TableSpec {
    /// Height of the table top (metres).
    pub height: f32,
    /// Extent of the top in x and y (metres).
    pub size: [f32; 2],
    /// Centre of the top in x and y (metres).
    pub centre: [f32; 2],
}

impl Default for TableSpec {
    fn default() -> Self {
        Self {
            height: 0.0,
            size: [2.0, 2.0],
            centre: [0.4, 0.0],
        }
    }
}

/// A handle to a collider that particles touch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct ColliderId(pub usize);

/// A collider that particles touch, and how.
#[derive(Clone, Debug)]
struct ContactCollider {
    name: String,
    collider: ColliderHandle,
    body: Option<RigidBodyHandle>,
    material: ContactMaterial,
}

/// The rigid side of a scene.
#[derive(Clone)]
pub struct RigidWorld {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    contact: Vec<ContactCollider>,
    ground_height: f32,
}

impl RigidWorld {
    /// A world with only the table.
    pub fn new(table: &TableSpec) -> Self {
        let mut colliders = ColliderSet::new();
        let thickness = 0.05;
        let [sx, sy] = table.size;
        let top = ColliderBuilder::cuboid(sx / 2.0, sy / 2.0, thickness / 2.0)
            .translation(Vec3::new(
                table.centre[0],
                table.centre[1],
                table.height - thickness / 2.0,
            ))
            .build();
        let handle = colliders.insert(top);
        let ground_height = colliders[handle].compute_aabb().maxs.z;
        Self {
            bodies: RigidBodySet::new(),
            colliders,
            contact: Vec::new(),
            ground_height,
        }
    }

    /// Height of the table top: the particles' ground plane.
    pub fn ground_height(&self) -> f32 {
        self.ground_height
    }

    fn check(
        &self,
        name: &str,
        pose: &Pose,
        material: &ContactMaterial,
    ) -> Result<(), RigidWorldError> {
        if self.contact.len() >= MAX_CONTACT_COLLIDERS {
            return Err(RigidWorldError::TooManyColliders);
        }
        if !pose.is_finite() {
            return Err(RigidWorldError::NonFinitePose {
                name: name.to_string(),
            });
        }
        for (field, value) in [
            ("elasticity", material.elasticity),
            ("friction", material.friction),
            ("margin", material.margin),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(RigidWorldError::BadMaterial {
                    name: name.to_string(),
                    field,
                    value,
                });
            }
        }
        Ok(())
    }

    /// Adds a fixed fixture.
    pub fn add_fixture(
        &mut self,
        name: &str,
        shape: SharedShape,
        pose: Pose,
        material: ContactMaterial,
    ) -> Result<ColliderId, RigidWorldError> {
        self.check(name, &pose, &material)?;
        let collider = self
            .colliders
            .insert(ColliderBuilder::new(shape).position(pose).build());
        self.contact.push(ContactCollider {
            name: name.to_string(),
            collider,
            body: None,
            material,
        });
        Ok(ColliderId(self.contact.len() - 1))
    }

    /// Adds a kinematic collider (a gripper finger, a pusher) at `pose`.
    pub fn add_kinematic(
        &mut self,
        name: &str,
        shape: SharedShape,
        pose: Pose,
        material: ContactMaterial,
    ) -> Result<ColliderId, RigidWorldError> {
        self.check(name, &pose, &material)?;
        let body = self.bodies.insert(
            RigidBodyBuilder::kinematic_position_based()
                .pose(pose)
                .build(),
        );
        let collider = self.colliders.insert_with_parent(
            ColliderBuilder::new(shape).build(),
            body,
            &mut self.bodies,
        );
        self.contact.push(ContactCollider {
            name: name.to_string(),
            collider,
            body: Some(body),
            material,
        });
        Ok(ColliderId(self.contact.len() - 1))
    }

    /// Sets where a kinematic collider will be at the end of the next frame.
    pub fn set_kinematic_target(
        &mut self,
        id: ColliderId,
        pose: Pose,
    ) -> Result<(), RigidWorldError> {
        let entry = &self.contact[id.0];
        let Some(body) = entry.body else {
            return Err(RigidWorldError::NotKinematic {
                name: entry.name.clone(),
            });
        };
        if !pose.is_finite() {
            return Err(RigidWorldError::NonFinitePose {
                name: entry.name.clone(),
            });
        }
        self.bodies[body].set_next_kinematic_position(pose);
        Ok(())
    }

    /// How particles meet a collider.
    pub fn material(&self, id: ColliderId) -> ContactMaterial {
        self.contact[id.0].material
    }

    /// The current pose of a collider's body (or of the collider, for a fixture).
    pub fn pose(&self, id: ColliderId) -> Pose {
        let entry = &self.contact[id.0];
        match entry.body {
            Some(body) => *self.bodies[body].position(),
            None => *self.colliders[entry.collider].position(),
        }
    }

    /// The collider's motion over the coming frame of `frame_dt` seconds.
    fn motion(&self, entry: &ContactCollider, frame_dt: f32) -> ColliderMotion {
        let collider: &Collider = &self.colliders[entry.collider];
        let (start, end, local) = match entry.body {
            Some(body) => {
                let rb = &self.bodies[body];
                let local = collider
                    .position_wrt_parent()
                    .copied()
                    .unwrap_or(Pose::IDENTITY);
                (*rb.position(), *rb.next_position(), local)
            }
            None => (*collider.position(), *collider.position(), Pose::IDENTITY),
        };
        let turn = end.rotation * start.rotation.inverse();
        let shape = collider.shape();
        let convex_parts = shape.is_convex()
            || shape
                .as_compound()
                .is_some_and(|c| c.shapes().iter().all(|(_, part)| part.is_convex()));
        let mut swept = shape.compute_aabb(&(start * local));
        swept.merge(&shape.compute_aabb(&(end * local)));
        ColliderMotion {
            collider: entry.collider,
            start,
            end,
            local,
            linear_velocity: (end.translation - start.translation) / frame_dt,
            angular_velocity: turn.to_scaled_axis() / frame_dt,
            material: entry.material,
            force_face: entry
                .material
                .force_face
                .map(|f| (end * local).rotation * Vec3::from(f)),
            distance_bounds_contact: start == end && convex_parts,
            swept,
        }
    }

    /// Takes the motion of every collider over the next frame and marks, per
    /// particle, the colliders it may touch during it.
    pub fn frame_motion(&self, state: &ParticleState, frame_dt: f32) -> FrameMotion<'_> {
        let colliders: Vec<ColliderMotion> = self
            .contact
            .iter()
            .map(|e| self.motion(e, frame_dt))
            .collect();
        let max_speed = state.v.iter().map(|v| v.length()).fold(0.0f32, f32::max);
        let reach = QUERY_DISTANCE + 2.0 * max_speed * frame_dt;
        let boxes: Vec<Aabb> = colliders
            .iter()
            .map(|c| c.swept.loosened(reach + c.material.margin))
            .collect();
        let near = state
            .x
            .iter()
            .map(|p| {
                boxes.iter().enumerate().fold(0u32, |mask, (k, b)| {
                    if b.contains_local_point(*p) {
                        mask | (1 << k)
                    } else {
                        mask
                    }
                })
            })
            .collect();
        FrameMotion {
            world: self,
            colliders,
            near,
            ground_height: self.ground_height,
            frame_dt,
        }
    }

    /// Moves every kinematic collider to its target: the frame is over.
    pub fn finish_frame(&mut self) {
        for entry in &self.contact {
            if let Some(body) = entry.body {
                let rb = &mut self.bodies[body];
                let target = *rb.next_position();
                rb.set_position(target, false);
            }
        }
        self.bodies
            .propagate_modified_body_positions_to_colliders(&mut self.colliders);
    }
}

/// One collider's motion over a frame: its body pose goes from `start` to
/// `end` (translation linear, rotation by SLERP), the collider sits at `local`
/// in its body.
#[derive(Clone, Debug)]
pub struct ColliderMotion {
    collider: ColliderHandle,
    start: Pose,
    end: Pose,
    local: Pose,
    linear_velocity: Vec3,
    angular_velocity: Vec3,
    /// How particles meet it.
    pub material: ContactMaterial,
    /// The world direction of the face whose contacts count toward its force, if one is set.
    pub force_face: Option<Vec3>,
    /// Whether a particle's distance from it bounds the particle's contacts
    /// for the whole frame: it stays put during the frame and is made of
    /// convex parts, so inside and outside are exact.
    pub distance_bounds_contact: bool,
    swept: Aabb,
}

impl ColliderMotion {
    /// Whether a contact with `normal` counts toward the collider's reported force.
    #[inline]
    pub fn counts_force(&self, normal: Vec3) -> bool {
        self.force_face
            .is_none_or(|face| normal.dot(face) > std::f32::consts::FRAC_1_SQRT_2)
    }
}

/// A contact of a point with a collider surface.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceContact {
    /// Unit normal, pointing out of the collider towards the point.
    pub normal: Vec3,
    /// Signed distance of the point to the surface: negative inside.
    pub distance: f32,
    /// Velocity of the collider's material at the point.
    pub velocity: Vec3,
}

impl ColliderMotion {
    /// The body pose at fraction `t` of the frame.
    fn body_pose(&self, t: f32) -> Pose {
        self.start.lerp(&self.end, t)
    }
}

/// The rigid world as the integrators see it during one frame.
pub struct FrameMotion<'w> {
    world: &'w RigidWorld,
    colliders: Vec<ColliderMotion>,
    /// Bit k of `near[i]`: particle i may touch collider k during the frame.
    pub near: Vec<u32>,
    /// Height of the table top (metres).
    pub ground_height: f32,
    /// Duration of the frame (s).
    pub frame_dt: f32,
}

impl FrameMotion<'_> {
    /// Number of colliders.
    pub fn len(&self) -> usize {
        self.colliders.len()
    }

    /// Whether there are no colliders.
    pub fn is_empty(&self) -> bool {
        self.colliders.is_empty()
    }

    /// The motion of collider `k`.
    pub fn collider(&self, k: usize) -> &ColliderMotion {
        &self.colliders[k]
    }

    /// Writes the pose of every collider's body at fraction `t` of the frame into `out`.
    pub fn body_poses_into(&self, t: f32, out: &mut Vec<Pose>) {
        out.clear();
        out.extend(self.colliders.iter().map(|c| c.body_pose(t)));
    }

    /// The colliders particle `i` may touch during the frame, by index.
    #[inline]
    pub fn near_colliders(&self, i: usize) -> impl Iterator<Item = usize> {
        let mut mask = self.near[i];
        std::iter::from_fn(move || {
            (mask != 0).then(|| {
                let k = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                k
            })
        })
    }

    /// The distance of point `p` from collider `k`'s solid (zero inside it)
    /// with its body at `body_pose`.
    #[inline]
    pub fn solid_distance(&self, k: usize, body_pose: &Pose, p: Vec3) -> f32 {
        let motion = &self.colliders[k];
        let shape = self.world.colliders[motion.collider].shape();
        shape.distance_to_point(&(*body_pose * motion.local), p, true)
    }

    /// The contact of point `p` with collider `k` whose body is at `body_pose`,
    /// if `p` is within `QUERY_DISTANCE` of its surface.
    #[inline]
    pub fn contact(&self, k: usize, body_pose: &Pose, p: Vec3) -> Option<SurfaceContact> {
        let motion = &self.colliders[k];
        let shape = self.world.colliders[motion.collider].shape();
        let pose = *body_pose * motion.local;
        let proj = shape.project_point_with_max_dist(&pose, p, false, QUERY_DISTANCE)?;
        let offset = p - proj.point;
        let length = offset.length();
        if length < 1e-9 {
            return None;
        }
        let (normal, distance) = if proj.is_inside {
            (-offset / length, -length)
        } else {
            (offset / length, length)
        };
        let velocity =
            motion.linear_velocity + motion.angular_velocity.cross(p - body_pose.translation);
        Some(SurfaceContact {
            normal,
            distance,
            velocity,
        })
    }
}
