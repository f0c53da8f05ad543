//! The benchmark harness behind `deformgen bench`: `physics` (frames per
//! second of the push scene), `perturb` (states per minute of a strategy),
//! `warp` (microseconds per trajectory of a warp method) and `ipc` (policy
//! round trips and closed-loop frames per second).

pub mod ipc;
pub mod openpi_echo;
pub mod perturb;
pub mod physics;
pub mod push_scene;
pub mod warp;
