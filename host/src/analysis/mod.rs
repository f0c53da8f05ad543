//! Measures over particle states.

pub mod chamfer;
pub mod plausibility;
pub mod procrustes;
