//! Episodes: a task's scene, demonstrations (recorded or scripted by
//! keyframes), and replaying commands to a verdict.

pub mod demo;
pub mod keyframes;
pub mod replay;
pub mod scene;
