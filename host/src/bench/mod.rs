//! The benchmark harness behind `deformgen bench`: `physics` (frames per
//! second of the push scene), `perturb` (states per minute of a strategy)
//! and `warp` (microseconds per trajectory of a warp method).

pub mod perturb;
pub mod physics;
pub mod push_scene;
pub mod warp;
