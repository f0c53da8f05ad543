//! A task's scene, ready to run: the table and fixtures in a rigid world,
//! the robot at its start pose with the gripper's fingers in that world,
//! and the object at its initial state. One call advances it a 30 Hz frame
//! under an 8-D command, with the simulator it is given. A scene is plain
//! data: clone it to branch an episode.

use glam::{DQuat, DVec3};
use nalgebra::Isometry3;
use rapier3d::math::Pose;
use thiserror::Error;

use crate::robot::controller::{CommandError, Robot};
use crate::robot::gripper::Gripper;
use crate::sim::body::{Body, ParticleState};
use crate::sim::integrator::FrameReport;
use crate::sim::material::ContactMaterial;
use crate::sim::rigid_world::{RigidWorld, RigidWorldError};
use crate::sim::simulator::Simulator;
use crate::task::spec::Task;

/// Why a scene could not be built.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A fixture or a finger could not be placed in the rigid world.
    #[error("cannot build the scene: {0}")]
    World(#[from] RigidWorldError),
}

/// Everything one episode changes.
#[derive(Clone)]
pub struct Scene {
    /// The object.
    pub body: Body,
    /// The object's positions and velocities.
    pub state: ParticleState,
    /// Table, fixtures and fingers.
    pub world: RigidWorld,
    /// The arm.
    pub robot: Robot,
    /// The gripper's fingers.
    pub gripper: Gripper,
    last_report: FrameReport,
}

/// A tool pose of the robot as a rapier pose.
pub fn to_pose(pose: &Isometry3<f64>) -> Pose {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    Pose::from_parts(
        DVec3::new(t.x, t.y, t.z).as_vec3(),
        DQuat::from_xyzw(q.i, q.j, q.k, q.w).as_quat(),
    )
}

impl Scene {
    /// The scene of `task` with the object at `state`.
    pub fn new(task: &Task, state: ParticleState) -> Result<Self, SceneError> {
        let mut world = RigidWorld::new(&task.spec.table);
        for fixture in &task.spec.fixtures {
            world.add_fixture(
                &fixture.name,
                fixture.collider_shape(),
                fixture.pose(),
                ContactMaterial::FIXTURE.with_rule(task.spec.contact),
            )?;
        }
        let robot = Robot::at_start();
        let gripper = Gripper::new(
            &mut world,
            task.spec.gripper.clone(),
            task.spec.contact,
            to_pose(&robot.tool_pose()),
        )?;
        Ok(Self {
            body: task.body.clone(),
            state,
            world,
            robot,
            gripper,
            last_report: FrameReport::default(),
        })
    }

    /// One frame under `command` (8-D), advanced by `simulator`. A refused command changes nothing.
    pub fn step(
        &mut self,
        simulator: &mut Simulator,
        command: &[f32; 8],
    ) -> Result<&FrameReport, CommandError> {
        self.robot.step(command)?;
        self.gripper
            .command(
                &mut self.world,
                to_pose(&self.robot.tool_pose()),
                self.robot.gripper(),
                &self.last_report,
            )
            .expect("the fingers are kinematic and the tool pose is finite");
        self.last_report = simulator.step(&self.body, &mut self.state, &mut self.world);
        Ok(&self.last_report)
    }
}
