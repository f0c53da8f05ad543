//! The benchmark harness behind `deformgen bench`: `physics` (frames per
//! second of the push scene) and `perturb` (states per minute of a strategy).

pub mod perturb;
pub mod physics;
pub mod push_scene;
