//! The benchmark harness behind `deformgen bench`: `physics` (frames per
//! second of the push scene), `perturb` (states per minute of a strategy),
//! `warp` (microseconds per trajectory of a warp method), `ipc` (policy
//! round trips and closed-loop frames per second) and `plugins` (a call's
//! cost through a plugin process), and the echo policy
//! servers it measures round trips against. It is the `bench` feature (on
//! by default): a build without it has neither the command nor the echo
//! servers.

pub mod iox2_echo;
pub mod ipc;
pub mod openpi_echo;
pub mod perturb;
pub mod physics;
pub mod plugins;
pub mod warp;
