//! The push scene: an object on the table and a kinematic box sweeping
//! through it sideways. `bench physics`, the fidelity report and the
//! simulator's tests run it.

use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;

use crate::sim::body::{Body, ParticleState};
use crate::sim::integrator::FrameReport;
use crate::sim::material::ContactMaterial;
use crate::sim::rigid_world::{ColliderId, RigidWorld, RigidWorldError, TableSpec};
use crate::sim::simulator::{FRAME_RATE, Simulator};
use crate::sim::spatial_sort::bounds;

/// Half extents of the pusher box (metres): 10 cm wide, 2 cm thick, 6.5 cm tall.
const PUSHER_HALF: Vec3 = Vec3::new(0.05, 0.01, 0.0325);

/// The pusher's speed in `bench physics` and its criterion twin (m/s).
pub const PUSH_SPEED: f32 = 0.1;

/// An object on the table and a pusher moving along +y through its middle.
pub struct PushScene {
    /// The object.
    pub body: Body,
    /// Its state.
    pub state: ParticleState,
    /// The table and the pusher.
    pub world: RigidWorld,
    pusher: ColliderId,
    velocity: Vec3,
}

impl PushScene {
    /// The object at rest, the pusher 2 cm clear of its -y side, moving at
    /// `speed` m/s along +y. The pusher reaches 5 mm into the table so it
    /// also sweeps a flat sheet.
    pub fn new(body: Body, speed: f32) -> Result<Self, RigidWorldError> {
        let state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let (lo, hi) = bounds(&state.x);
        let start = Vec3::new(
            0.5 * (lo.x + hi.x),
            lo.y - 0.02 - PUSHER_HALF.y,
            world.ground_height() - 0.005 + PUSHER_HALF.z,
        );
        let shape = SharedShape::cuboid(PUSHER_HALF.x, PUSHER_HALF.y, PUSHER_HALF.z);
        let pusher = world.add_kinematic(
            "pusher",
            shape,
            Pose::from_translation(start),
            ContactMaterial::FINGER,
        )?;
        Ok(Self {
            body,
            state,
            world,
            pusher,
            velocity: Vec3::Y * speed,
        })
    }

    /// Moves the pusher on and simulates one frame.
    pub fn advance(&mut self, sim: &mut Simulator) -> FrameReport {
        let pose = self.world.pose(self.pusher);
        let target = Pose::from_translation(pose.translation + self.velocity / FRAME_RATE);
        // The pusher is kinematic and the pose finite: this cannot fail.
        self.world
            .set_kinematic_target(self.pusher, target)
            .expect("pusher is kinematic");
        sim.step(&self.body, &mut self.state, &mut self.world)
    }
}
