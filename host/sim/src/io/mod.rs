//! Writing files so that a reader never sees half of one: everything is
//! written beside its destination and renamed into place.

pub mod atomic;
pub mod npy;
