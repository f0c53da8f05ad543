//! The benchmark harness behind `deformgen bench`.

pub mod physics;
pub mod push_scene;
