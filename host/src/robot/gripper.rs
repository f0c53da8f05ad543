//! The parallel-jaw gripper: two kinematic finger boxes on either side of
//! the tool centre point, along the tool's y axis. They close as commanded
//! until the contact force on both exceeds a threshold, and then hold
//! (Real2Sim-Eval's rule); grasping is by contact and friction.

use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;
use serde::{Deserialize, Serialize};

use crate::sim::integrator::FrameReport;
use crate::sim::material::ContactMaterial;
use crate::sim::rigid_world::{ColliderId, RigidWorld, RigidWorldError};

/// The gripper's geometry and force rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GripperSpec {
    /// Half extents of a finger box: across the jaw (x), thickness (y), length (z), metres.
    pub finger_half_extents: [f32; 3],
    /// Gap between the inner faces when fully open (metres).
    pub max_gap: f32,
    /// The fingers stop closing once the contact force on each exceeds this (N).
    pub stop_force: f32,
}

impl Default for GripperSpec {
    fn default() -> Self {
        Self {
            finger_half_extents: [0.01, 0.0025, 0.02],
            max_gap: 0.08,
            stop_force: 2.0e4,
        }
    }
}

/// The gripper in a rigid world.
#[derive(Clone, Debug)]
pub struct Gripper {
    spec: GripperSpec,
    fingers: [ColliderId; 2],
    gap: f32,
}

impl Gripper {
    /// Adds the two fingers to `world`, open, at the tool pose `tool`.
    pub fn new(
        world: &mut RigidWorld,
        spec: GripperSpec,
        tool: Pose,
    ) -> Result<Self, RigidWorldError> {
        let [hx, hy, hz] = spec.finger_half_extents;
        let shape = SharedShape::cuboid(hx, hy, hz);
        let gap = spec.max_gap;
        let mut add = |side: f32, name: &str| {
            world.add_kinematic(
                name,
                shape.clone(),
                tool * finger_offset(&spec, side, gap),
                ContactMaterial::FINGER,
            )
        };
        let fingers = [add(1.0, "left finger")?, add(-1.0, "right finger")?];
        Ok(Self { spec, fingers, gap })
    }

    /// The gap between the inner faces (metres).
    pub fn gap(&self) -> f32 {
        self.gap
    }

    /// The two finger colliders.
    pub fn fingers(&self) -> [ColliderId; 2] {
        self.fingers
    }

    /// Whether both fingers pressed harder than the stop force in the frame `report` describes.
    pub fn is_stalled(&self, report: &FrameReport) -> bool {
        self.fingers.iter().all(|f| {
            report
                .contact_force
                .get(f.0)
                .is_some_and(|&force| force > self.spec.stop_force)
        })
    }

    /// Sets the fingers' targets for the next frame: the tool at `tool`,
    /// closed by `closure` (0 open, 1 closed). A stalled gripper (`last` is
    /// the previous frame's report) does not close further, but may open.
    pub fn command(
        &mut self,
        world: &mut RigidWorld,
        tool: Pose,
        closure: f32,
        last: &FrameReport,
    ) -> Result<(), RigidWorldError> {
        let wanted = self.spec.max_gap * (1.0 - closure.clamp(0.0, 1.0));
        if wanted > self.gap || !self.is_stalled(last) {
            self.gap = wanted;
        }
        for (finger, side) in self.fingers.iter().zip([1.0, -1.0]) {
            world
                .set_kinematic_target(*finger, tool * finger_offset(&self.spec, side, self.gap))?;
        }
        Ok(())
    }
}

/// A finger's pose in the tool frame: beside the tool centre point on side
/// `side` (+1 or -1) of its y axis, reaching back along -z.
fn finger_offset(spec: &GripperSpec, side: f32, gap: f32) -> Pose {
    let [_, hy, hz] = spec.finger_half_extents;
    Pose::from_translation(Vec3::new(0.0, side * (0.5 * gap + hy), -hz))
}
