//! Tasks: the success criteria of the paper's three tasks, each a pure
//! function of the particle history and the fixture geometry.

pub mod cloth_folding;
pub mod convex_fill;
pub mod keypoints;
pub mod outcome;
pub mod rope_routing;
pub mod spec;
pub mod toy_packing;
