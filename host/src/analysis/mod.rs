//! Measures over particle states.

pub mod chamfer;
pub mod coverage;
pub mod plausibility;
pub mod plots;
pub mod procrustes;
pub mod strain;
