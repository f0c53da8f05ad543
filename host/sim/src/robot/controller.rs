//! The robot as the simulator drives it: 8-D commands in the paper's
//! convention, [x, y, z, qw, qx, qy, qz, gripper] (base frame, metres,
//! gripper 0 open, 1 closed), solved by IK from the executed joints and
//! passed through the command filter, so executed poses lag commands.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use thiserror::Error;

use super::command_filter::CommandFilter;
use super::ik::{IkConfig, IkError, solve};
use super::kinematics::{Arm, JOINTS};

/// Quaternions whose norm is further than this from 1 are refused.
pub const UNIT_TOLERANCE: f32 = 1e-3;

/// Why a command was refused. The robot does not move on a refused command.
#[derive(Debug, Error, PartialEq)]
pub enum CommandError {
    /// A component is NaN or infinite.
    #[error("command component {index} ({name}) is {value}, not a finite number")]
    NonFinite {
        /// Index in the 8-D command.
        index: usize,
        /// Its name.
        name: &'static str,
        /// Its value.
        value: f32,
    },
    /// The orientation is not a unit quaternion.
    #[error(
        "the command's quaternion (qw, qx, qy, qz) has norm {norm}, not 1 (within {UNIT_TOLERANCE})"
    )]
    NonUnitQuaternion {
        /// Its norm.
        norm: f32,
    },
    /// The gripper value is outside [0, 1].
    #[error("the command's gripper value is {value}; it must be between 0 (open) and 1 (closed)")]
    GripperOutOfRange {
        /// The value.
        value: f32,
    },
    /// The pose cannot be reached.
    #[error(transparent)]
    Unreachable(#[from] IkError),
}

/// Names of the 8-D components.
pub const COMPONENTS: [&str; 8] = ["x", "y", "z", "qw", "qx", "qy", "qz", "gripper"];

/// Checks an 8-D command and splits it into a tool pose and a gripper value.
pub fn parse_command(command: &[f32; 8]) -> Result<(Isometry3<f64>, f32), CommandError> {
    if let Some(index) = command.iter().position(|v| !v.is_finite()) {
        return Err(CommandError::NonFinite {
            index,
            name: COMPONENTS[index],
            value: command[index],
        });
    }
    let [x, y, z, qw, qx, qy, qz, gripper] = *command;
    let norm = (qw * qw + qx * qx + qy * qy + qz * qz).sqrt();
    if (norm - 1.0).abs() > UNIT_TOLERANCE {
        return Err(CommandError::NonUnitQuaternion { norm });
    }
    if !(0.0..=1.0).contains(&gripper) {
        return Err(CommandError::GripperOutOfRange { value: gripper });
    }
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(
        qw as f64, qx as f64, qy as f64, qz as f64,
    ));
    Ok((
        Isometry3::from_parts(Translation3::new(x as f64, y as f64, z as f64), rotation),
        gripper,
    ))
}

/// A tool pose and gripper value as an 8-D vector.
pub fn to_command(pose: &Isometry3<f64>, gripper: f32) -> [f32; 8] {
    let t = pose.translation.vector;
    let q = pose.rotation.quaternion();
    [
        t.x as f32, t.y as f32, t.z as f32, q.w as f32, q.i as f32, q.j as f32, q.k as f32, gripper,
    ]
}

/// Real2Sim-Eval's start position of the flange (metres, base frame),
/// reached at [`START_JOINTS_DEG`]; the tool centre point is
/// [`TOOL_OFFSET`] further along the flange's z.
pub const START_FLANGE: [f64; 3] = [0.2568, 0.0, 0.4005];

/// Real2Sim-Eval's start joint angles (degrees).
pub const START_JOINTS_DEG: [f64; JOINTS] = [0.0, -45.0, 0.0, 30.0, 0.0, 75.0, 0.0];

/// The start joint angles in radians.
pub fn start_joints() -> [f64; JOINTS] {
    START_JOINTS_DEG.map(f64::to_radians)
}

/// The gripper's length along the flange's z axis (metres).
pub const TOOL_OFFSET: f64 = 0.172;

/// The tool pointing straight down (its z along world -z), turned by `yaw` (radians) about world z.
pub fn tool_down(yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI)
}

/// The flange pose of tool pose `tool`: [`TOOL_OFFSET`] back along the tool's z.
pub fn flange_of(tool: &Isometry3<f64>) -> Isometry3<f64> {
    tool * Translation3::new(0.0, 0.0, -TOOL_OFFSET)
}

/// The start pose of the tool centre point: forward kinematics at the start joints.
pub fn start_pose() -> Isometry3<f64> {
    Arm::xarm7(TOOL_OFFSET).forward(&start_joints())
}

/// What the arm does with a pose its IK does not reach to within 0.1 mm
/// and 1 mrad.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum IkRule {
    /// Ours: the command is refused ([`CommandError::Unreachable`]).
    #[default]
    Refuse,
    /// Real2Sim-Eval's: the IK's last joint angles are taken if their flange
    /// is within [`RELEASED_IK_POSITION`] of the commanded flange and their
    /// rotation matrix within [`RELEASED_IK_ROTATION`] (Frobenius norm of
    /// the difference); else the arm holds its joints for the frame. No
    /// pose command is refused.
    Released,
}

/// The released IK check's position tolerance (metres, at the flange).
pub const RELEASED_IK_POSITION: f64 = 0.01;
/// The released IK check's rotation tolerance: the Frobenius norm of the
/// difference of the rotation matrices (0.01 is about 0.4 degrees).
pub const RELEASED_IK_ROTATION: f64 = 0.01;

/// Whether the flange of tool pose `reached` passes the released IK check
/// against the flange of tool pose `target`.
fn released_ik_accepts(reached: &Isometry3<f64>, target: &Isometry3<f64>) -> bool {
    let (reached, target) = (flange_of(reached), flange_of(target));
    let position = (reached.translation.vector - target.translation.vector).norm();
    let rotation = (reached.rotation.to_rotation_matrix().matrix()
        - target.rotation.to_rotation_matrix().matrix())
    .norm();
    position <= RELEASED_IK_POSITION && rotation <= RELEASED_IK_ROTATION
}

/// The arm and gripper state the commands move.
#[derive(Clone, Debug)]
pub struct Robot {
    arm: Arm,
    ik: IkConfig,
    ik_rule: IkRule,
    filter: CommandFilter,
    joints: [f64; JOINTS],
    gripper: f32,
    held_frames: u64,
}

impl Robot {
    /// The xArm7 with its gripper at the start joints, gripper open.
    pub fn at_start() -> Self {
        Self {
            arm: Arm::xarm7(TOOL_OFFSET),
            ik: IkConfig::default(),
            ik_rule: IkRule::default(),
            filter: CommandFilter::default(),
            joints: start_joints(),
            gripper: 0.0,
            held_frames: 0,
        }
    }

    /// Answers poses out of the IK's reach by `rule` from now on.
    pub fn set_ik_rule(&mut self, rule: IkRule) {
        self.ik_rule = rule;
    }

    /// Frames the arm held its joints because a pose failed the released IK check.
    pub fn held_frames(&self) -> u64 {
        self.held_frames
    }

    /// The frame of every joint and, last, the tool frame, at the executed joints.
    pub fn link_frames(&self) -> [Isometry3<f64>; JOINTS + 1] {
        self.arm.frames(&self.joints)
    }

    /// Executed joint angles.
    pub fn joints(&self) -> &[f64; JOINTS] {
        &self.joints
    }

    /// The executed state in the 8-D convention.
    pub fn state(&self) -> [f32; 8] {
        to_command(&self.arm.forward(&self.joints), self.gripper)
    }

    /// The executed tool pose.
    pub fn tool_pose(&self) -> Isometry3<f64> {
        self.arm.forward(&self.joints)
    }

    /// The executed gripper value (0 open, 1 closed).
    pub fn gripper(&self) -> f32 {
        self.gripper
    }

    /// One 30 Hz frame towards `command`. A refused command leaves the robot where it is.
    pub fn step(&mut self, command: &[f32; 8]) -> Result<(), CommandError> {
        let (target, gripper) = parse_command(command)?;
        let goal = match solve(&self.arm, &target, &self.joints, &self.ik) {
            Ok(goal) => goal,
            Err(IkError::Unreachable { closest, .. }) if self.ik_rule == IkRule::Released => {
                if released_ik_accepts(&self.arm.forward(&closest), &target) {
                    closest
                } else {
                    self.held_frames += 1;
                    self.joints
                }
            }
            Err(e) => return Err(e.into()),
        };
        self.joints = self.filter.step_joints(&self.joints, &goal);
        self.gripper = self
            .filter
            .step_gripper(self.gripper as f64, gripper as f64) as f32;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> Isometry3<f64> {
        start_pose()
    }

    fn robot() -> Robot {
        Robot::at_start()
    }

    #[test]
    fn the_flange_starts_where_the_released_code_puts_it() {
        let flange = Arm::xarm7(0.0).forward(&start_joints());
        let p = flange.translation.vector;
        let [x, y, z] = START_FLANGE;
        assert!(
            (p - nalgebra::Vector3::new(x, y, z)).norm() < 5e-4,
            "flange at {p} at the released joints"
        );
        println!(
            "flange at {:?}, tool centre point at {:?}",
            p.as_slice(),
            start_pose().translation.vector.as_slice()
        );
        // The tool centre point hangs TOOL_OFFSET below it, the tool pointing down.
        let tool = start_pose();
        let down = tool.rotation * nalgebra::Vector3::z();
        assert!(down.z < -0.99, "{down}");
        assert!((tool.translation.vector - p).norm() - TOOL_OFFSET < 1e-9);
        assert!(Arm::xarm7(TOOL_OFFSET).within_limits(&start_joints()));
    }

    #[test]
    fn executed_poses_lag_and_then_reach_the_command() {
        let mut robot = robot();
        let target = Isometry3::from_parts(Translation3::new(0.45, 0.15, 0.1), start().rotation);
        let command = to_command(&target, 1.0);
        let mut distances = Vec::new();
        for _ in 0..120 {
            robot.step(&command).unwrap();
            distances
                .push((robot.tool_pose().translation.vector - target.translation.vector).norm());
        }
        assert!(
            distances[0] > 0.2,
            "one frame does not jump to the command ({})",
            distances[0]
        );
        assert!(
            distances.windows(2).all(|w| w[1] <= w[0] + 1e-9),
            "the approach is monotonic"
        );
        assert!(
            distances[119] < 1e-3,
            "reached within 1 mm after 4 s ({})",
            distances[119]
        );
        // The gripper closes at 2/30 per frame: 15 frames from open to closed.
        let mut fresh = self::robot();
        for frame in 1..=15 {
            fresh.step(&to_command(&start(), 1.0)).unwrap();
            assert!((fresh.gripper() - (frame as f32 * 2.0 / 30.0).min(1.0)).abs() < 1e-6);
        }
    }

    #[test]
    fn the_released_rule_takes_near_misses_and_holds_at_far_ones() {
        // Out along x at the table, tool down, to the first pose the IK
        // misses (our rule refuses it).
        let pose = |x: f64| {
            to_command(
                &Isometry3::from_parts(Translation3::new(x, 0.0, 0.05), tool_down(0.0)),
                0.0,
            )
        };
        let first_miss = (1..=700)
            .map(|mm| 0.5 + mm as f64 * 0.001)
            .find(|x| match robot().step(&pose(*x)) {
                Ok(()) => false,
                Err(CommandError::Unreachable(_)) => true,
                Err(e) => panic!("{e}"),
            })
            .expect("the arm reached everything to 1.2 m");
        let mut ours = robot();
        assert!(ours.step(&pose(first_miss)).is_err());
        let mut released = robot();
        released.set_ik_rule(IkRule::Released);
        let before = *released.joints();
        released.step(&pose(first_miss)).unwrap();
        assert_ne!(
            *released.joints(),
            before,
            "a near miss at {first_miss} m moves the arm"
        );
        assert_eq!(released.held_frames(), 0);

        // Far out of reach: not refused, the arm holds, the gripper still moves.
        let mut far = pose(3.0);
        far[7] = 1.0;
        let before = *released.joints();
        released.step(&far).unwrap();
        assert_eq!(*released.joints(), before);
        assert_eq!(released.held_frames(), 1);
        assert!(released.gripper() > 0.0);
        // Bad commands are still refused.
        far[7] = 2.0;
        assert!(matches!(
            released.step(&far),
            Err(CommandError::GripperOutOfRange { .. })
        ));
    }

    #[test]
    fn bad_commands_are_refused_and_the_robot_stays() {
        let mut robot = robot();
        let before = *robot.joints();
        let mut command = robot.state();
        command[4] = f32::NAN;
        assert!(
            robot
                .step(&command)
                .unwrap_err()
                .to_string()
                .contains("component 4 (qx) is NaN")
        );
        let mut command = robot.state();
        command[4] *= 1.5;
        assert!(matches!(
            robot.step(&command),
            Err(CommandError::NonUnitQuaternion { .. })
        ));
        let mut command = robot.state();
        command[7] = 2.0;
        assert!(matches!(
            robot.step(&command),
            Err(CommandError::GripperOutOfRange { value: 2.0 })
        ));
        let mut command = robot.state();
        command[0] = 3.0;
        assert!(matches!(
            robot.step(&command),
            Err(CommandError::Unreachable(IkError::Unreachable { .. }))
        ));
        assert_eq!(
            *robot.joints(),
            before,
            "no refused command moved the robot"
        );
    }
}
