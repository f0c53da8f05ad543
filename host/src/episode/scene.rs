//! A task's scene, ready to run: the table and fixtures in a rigid world,
//! the robot at its start pose with the gripper's fingers in that world,
//! the object at its initial state, and a simulator. One call advances it a
//! 30 Hz frame under an 8-D command.

use glam::{DQuat, DVec3};
use nalgebra::Isometry3;
use rapier3d::math::Pose;
use thiserror::Error;

use crate::robot::controller::{CommandError, Robot};
use crate::robot::gripper::Gripper;
use crate::robot::ik::IkError;
use crate::sim::body::{Body, ParticleState};
use crate::sim::integrator::FrameReport;
use crate::sim::material::ContactMaterial;
use crate::sim::rigid_world::{RigidWorld, RigidWorldError};
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};
use crate::task::spec::Task;

/// Why a scene could not be built.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A fixture or a finger could not be placed in the rigid world.
    #[error("cannot build the scene: {0}")]
    World(#[from] RigidWorldError),
    /// The robot's start pose is out of reach.
    #[error("cannot place the robot at its start pose: {0}")]
    Robot(#[from] IkError),
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
}

/// Everything one episode changes, and what changes it.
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
    simulator: Simulator,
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
    /// The scene of `task` with the object at `state`, simulated as `config` says.
    pub fn new(
        task: &Task,
        state: ParticleState,
        config: SimulatorConfig,
    ) -> Result<Self, SceneError> {
        let simulator = Simulator::new(config)?;
        let mut world = RigidWorld::new(&task.spec.table);
        for fixture in &task.spec.fixtures {
            world.add_fixture(
                &fixture.name,
                fixture.collider_shape(),
                fixture.pose(),
                ContactMaterial::FIXTURE,
            )?;
        }
        let robot = Robot::at_start()?;
        let gripper = Gripper::new(
            &mut world,
            task.spec.gripper.clone(),
            to_pose(&robot.tool_pose()),
        )?;
        Ok(Self {
            body: task.body.clone(),
            state,
            world,
            robot,
            gripper,
            simulator,
            last_report: FrameReport::default(),
        })
    }

    /// One frame under `command` (8-D). A refused command changes nothing.
    pub fn step(&mut self, command: &[f32; 8]) -> Result<&FrameReport, CommandError> {
        self.robot.step(command)?;
        self.gripper
            .command(
                &mut self.world,
                to_pose(&self.robot.tool_pose()),
                self.robot.gripper(),
                &self.last_report,
            )
            .expect("the fingers are kinematic and the tool pose is finite");
        self.last_report = self
            .simulator
            .step(&self.body, &mut self.state, &mut self.world);
        Ok(&self.last_report)
    }
}
