//! deformgen: from one demonstration of a deformable-object task, many
//! physically valid demonstrations, simulated on a CPU.

pub use deformgen_sim::{error, io, names, robot, sim};

pub mod analysis;
pub mod episode;
pub mod eval;
pub mod experiment;
pub mod fidelity;
pub mod ipc;
pub mod pipeline;
pub mod plugin;
pub mod policy;
pub mod record;
pub mod render;
pub mod serve;
pub mod task;
pub mod train;
