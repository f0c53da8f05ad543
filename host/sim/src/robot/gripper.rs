//! The parallel-jaw gripper: two kinematic finger boxes on either side of
//! the tool centre point, along the tool's y axis. They close as commanded,
//! at a bounded speed, until the contact force on both exceeds a threshold;
//! then they hold their gap until the force on both falls below a release
//! threshold or the command opens them (Real2Sim-Eval's rule). Grasping is
//! by contact and friction.
//!
//! Two rules ([`GripperRule`]): ours counts the force on the whole finger
//! and holds the gap; the released one counts only the fingers' inner faces
//! and, while it holds under the stop force, closes on by `retighten` of its
//! travel a frame.

use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;
use serde::{Deserialize, Serialize};

use crate::sim::integrator::FrameReport;
use crate::sim::material::{ContactMaterial, ContactRule};
use crate::sim::rigid_world::{ColliderId, RigidWorld, RigidWorldError};

/// How the gripper decides to stop closing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperRule {
    /// The force on the whole finger; a hold keeps its gap.
    #[default]
    Ours,
    /// Real2Sim-Eval's: the force on the inner faces only; a hold whose
    /// force falls under the stop force closes on by `retighten` a frame.
    Released,
}

/// The gripper's geometry and force rule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GripperSpec {
    /// The force rule.
    pub rule: GripperRule,
    /// Released rule: the fraction of the travel a weakening hold closes by per frame.
    pub retighten: f32,
    /// Half extents of a finger box: across the jaw (x), thickness (y), length (z), metres.
    pub finger_half_extents: [f32; 3],
    /// Gap between the inner faces when fully open (metres).
    pub max_gap: f32,
    /// Gap between the inner faces when fully closed (metres): the pads'
    /// compliance, which keeps a pinched sheet between them.
    pub min_gap: f32,
    /// The fingers stop closing once the contact force on each exceeds this (N).
    pub stop_force: f32,
    /// A held grasp counts as released once the force on both is below this (N).
    pub release_force: f32,
    /// The gap changes by at most this fraction of `max_gap` per frame.
    pub max_step: f32,
}

impl Default for GripperSpec {
    fn default() -> Self {
        Self {
            rule: GripperRule::Ours,
            retighten: 0.05,
            finger_half_extents: [0.01, 0.0025, 0.02],
            max_gap: 0.085,
            min_gap: 0.0,
            stop_force: 2.0e4,
            release_force: 100.0,
            max_step: 2.0 / 30.0,
        }
    }
}

impl GripperSpec {
    /// Checks that the sizes, gaps, forces and rate make a gripper; says what does not.
    pub fn check(&self) -> Result<(), String> {
        if !self
            .finger_half_extents
            .iter()
            .all(|e| e.is_finite() && *e > 0.0)
        {
            return Err(format!(
                "finger_half_extents {:?} must all be positive",
                self.finger_half_extents
            ));
        }
        if !(self.min_gap >= 0.0 && self.min_gap < self.max_gap && self.max_gap.is_finite()) {
            return Err(format!(
                "min_gap {} and max_gap {} must satisfy 0 <= min_gap < max_gap",
                self.min_gap, self.max_gap
            ));
        }
        if !(self.release_force >= 0.0 && self.release_force < self.stop_force) {
            return Err(format!(
                "release_force {} and stop_force {} must satisfy 0 <= release_force < stop_force",
                self.release_force, self.stop_force
            ));
        }
        if !(self.retighten >= 0.0 && self.retighten <= 1.0) {
            return Err(format!(
                "retighten {} must be within [0, 1]",
                self.retighten
            ));
        }
        if !(self.max_step > 0.0 && self.max_step <= 1.0) {
            return Err(format!("max_step {} must be within (0, 1]", self.max_step));
        }
        Ok(())
    }
}

/// The gripper in a rigid world.
#[derive(Clone, Debug)]
pub struct Gripper {
    spec: GripperSpec,
    fingers: [ColliderId; 2],
    gap: f32,
    holding: bool,
}

impl Gripper {
    /// Adds the two fingers to `world`, open, at the tool pose `tool`,
    /// answering contacts by `contact`.
    pub fn new(
        world: &mut RigidWorld,
        spec: GripperSpec,
        contact: ContactRule,
        tool: Pose,
    ) -> Result<Self, RigidWorldError> {
        let [hx, hy, hz] = spec.finger_half_extents;
        let shape = SharedShape::cuboid(hx, hy, hz);
        let gap = spec.max_gap;
        let mut add = |side: f32, name: &str| {
            // A finger's inner face looks towards the other finger.
            let force_face = (spec.rule == GripperRule::Released).then_some([0.0, -side, 0.0]);
            let material = ContactMaterial {
                force_face,
                ..ContactMaterial::FINGER.with_rule(contact)
            };
            world.add_kinematic(
                name,
                shape.clone(),
                tool * finger_offset(&spec, side, gap),
                material,
            )
        };
        let fingers = [add(1.0, "left finger")?, add(-1.0, "right finger")?];
        Ok(Self {
            spec,
            fingers,
            gap,
            holding: false,
        })
    }

    /// The gap between the inner faces (metres).
    pub fn gap(&self) -> f32 {
        self.gap
    }

    /// The gripper's settings.
    pub fn spec(&self) -> &GripperSpec {
        &self.spec
    }

    /// The two finger colliders.
    pub fn fingers(&self) -> [ColliderId; 2] {
        self.fingers
    }

    /// Whether the fingers hold their gap on a grasped object.
    pub fn is_holding(&self) -> bool {
        self.holding
    }

    /// The force on each finger in the frame `report` describes.
    fn forces(&self, report: &FrameReport) -> [f32; 2] {
        self.fingers
            .map(|f| report.contact_force.get(f.0).copied().unwrap_or(0.0))
    }

    /// Sets the fingers' targets for the next frame: the tool at `tool`,
    /// closed by `closure` (0 open, 1 closed). `last` is the previous
    /// frame's report: once both fingers pressed harder than the stop force
    /// the gripper holds, and closes no further until both fall below the
    /// release force (under the released rule, a hold on a finger pressed
    /// less than the stop force closes on by `retighten` a frame); it may
    /// always open.
    pub fn command(
        &mut self,
        world: &mut RigidWorld,
        tool: Pose,
        closure: f32,
        last: &FrameReport,
    ) -> Result<(), RigidWorldError> {
        let forces = self.forces(last);
        if forces.iter().all(|&f| f > self.spec.stop_force) {
            self.holding = true;
        } else if forces.iter().all(|&f| f < self.spec.release_force) {
            self.holding = false;
        }
        let (open, closed) = (self.spec.max_gap, self.spec.min_gap);
        let wanted = open - (open - closed) * closure.clamp(0.0, 1.0);
        let step = self.spec.max_gap * self.spec.max_step;
        if wanted > self.gap {
            self.gap = wanted.min(self.gap + step);
            self.holding = false;
        } else if !self.holding {
            self.gap = wanted.max(self.gap - step);
        } else if self.spec.rule == GripperRule::Released
            && forces.iter().any(|&f| f <= self.spec.stop_force)
        {
            let retighten = (open - closed) * self.spec.retighten;
            self.gap = wanted.max(self.gap - retighten);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::rigid_world::TableSpec;

    /// The report of a frame whose fingers felt `forces`.
    fn report(gripper: &Gripper, forces: [f32; 2]) -> FrameReport {
        let mut contact_force = vec![0.0; gripper.fingers()[1].0 + 1];
        for (finger, force) in gripper.fingers().iter().zip(forces) {
            contact_force[finger.0] = force;
        }
        FrameReport { contact_force }
    }

    #[test]
    fn the_gap_closes_at_a_bounded_rate_holds_on_force_and_releases_below_the_release_force() {
        let mut world = RigidWorld::new(&TableSpec::default());
        let spec = GripperSpec {
            min_gap: 0.005,
            ..GripperSpec::default()
        };
        let mut gripper =
            Gripper::new(&mut world, spec.clone(), ContactRule::Ours, Pose::IDENTITY).unwrap();
        let step = spec.max_gap * spec.max_step;
        let free = report(&gripper, [0.0, 0.0]);
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &free)
            .unwrap();
        assert!((gripper.gap() - (spec.max_gap - step)).abs() < 1e-7);
        // One finger pressing is not a grasp; both are.
        let one = report(&gripper, [3.0e4, 0.0]);
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &one)
            .unwrap();
        assert!(!gripper.is_holding());
        let both = report(&gripper, [3.0e4, 2.5e4]);
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &both)
            .unwrap();
        assert!(gripper.is_holding());
        let held = gripper.gap();
        // Forces that fall, but not below the release force, keep the hold.
        let weaker = report(&gripper, [5.0e3, 200.0]);
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &weaker)
            .unwrap();
        assert_eq!(gripper.gap(), held);
        // Below it on both fingers the grasp is over and the fingers close on, to min_gap.
        for _ in 0..40 {
            gripper
                .command(&mut world, Pose::IDENTITY, 1.0, &free)
                .unwrap();
        }
        assert!(!gripper.is_holding());
        assert!((gripper.gap() - spec.min_gap).abs() < 1e-7);
        // Opening is always allowed, also while holding.
        let mut holding =
            Gripper::new(&mut world, spec.clone(), ContactRule::Ours, Pose::IDENTITY).unwrap();
        let both = report(&holding, [3.0e4, 3.0e4]);
        let free = report(&holding, [0.0, 0.0]);
        holding
            .command(&mut world, Pose::IDENTITY, 0.5, &free)
            .unwrap();
        holding
            .command(&mut world, Pose::IDENTITY, 0.5, &both)
            .unwrap();
        let closed = holding.gap();
        assert!(holding.is_holding() && closed < spec.max_gap);
        holding
            .command(&mut world, Pose::IDENTITY, 0.0, &both)
            .unwrap();
        assert!(holding.gap() > closed && !holding.is_holding());
    }

    #[test]
    fn the_released_rule_retightens_a_weakening_hold_frame_by_frame() {
        let mut world = RigidWorld::new(&TableSpec::default());
        let spec = GripperSpec {
            rule: GripperRule::Released,
            stop_force: 3.0e4,
            ..GripperSpec::default()
        };
        let mut gripper = Gripper::new(
            &mut world,
            spec.clone(),
            ContactRule::Released,
            Pose::IDENTITY,
        )
        .unwrap();
        let free = report(&gripper, [0.0, 0.0]);
        let hard = report(&gripper, [4.0e4, 3.5e4]);
        let weak = report(&gripper, [2.0e4, 3.5e4]);
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &free)
            .unwrap();
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &hard)
            .unwrap();
        assert!(gripper.is_holding());
        let held = gripper.gap();
        gripper
            .command(&mut world, Pose::IDENTITY, 1.0, &hard)
            .unwrap();
        assert_eq!(gripper.gap(), held, "a firm hold keeps its gap");
        let travel = spec.max_gap - spec.min_gap;
        let mut gap = held;
        for _ in 0..3 {
            gripper
                .command(&mut world, Pose::IDENTITY, 1.0, &weak)
                .unwrap();
            assert!(gripper.is_holding());
            assert!(
                (gap - gripper.gap() - 0.05 * travel).abs() < 1e-6,
                "closes by 0.05 of its travel"
            );
            gap = gripper.gap();
        }
        // Ours holds the gap on the same weakening force.
        let mut ours = Gripper::new(
            &mut world,
            GripperSpec::default(),
            ContactRule::Ours,
            Pose::IDENTITY,
        )
        .unwrap();
        let (free, hard, weak) = (
            report(&ours, [0.0, 0.0]),
            report(&ours, [4.0e4, 3.5e4]),
            report(&ours, [2.0e4, 3.5e4]),
        );
        ours.command(&mut world, Pose::IDENTITY, 1.0, &free)
            .unwrap();
        ours.command(&mut world, Pose::IDENTITY, 1.0, &hard)
            .unwrap();
        let held = ours.gap();
        ours.command(&mut world, Pose::IDENTITY, 1.0, &weak)
            .unwrap();
        assert_eq!(ours.gap(), held);
        // Only the inner faces count under the released rule: the fingers' materials say so.
        let faces: Vec<_> = gripper
            .fingers()
            .iter()
            .map(|f| world.material(*f).force_face)
            .collect();
        assert_eq!(faces, vec![Some([0.0, -1.0, 0.0]), Some([0.0, 1.0, 0.0])]);
    }

    #[test]
    fn impossible_grippers_are_refused() {
        let bad = GripperSpec {
            min_gap: 0.09,
            ..GripperSpec::default()
        };
        assert!(bad.check().unwrap_err().contains("min_gap 0.09"));
        let bad = GripperSpec {
            max_step: 0.0,
            ..GripperSpec::default()
        };
        assert!(bad.check().unwrap_err().contains("max_step 0"));
        assert!(GripperSpec::default().check().is_ok());
    }
}
