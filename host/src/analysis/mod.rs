//! Measures over particle states.

pub mod chamfer;
