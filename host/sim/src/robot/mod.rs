//! The robot: the xArm7's kinematics, damped-least-squares inverse
//! kinematics, and the command filter that turns commanded end-effector poses
//! into executed ones as Real2Sim-Eval does.

pub mod command_filter;
pub mod controller;
pub mod gripper;
pub mod ik;
pub mod kinematics;
