//! The pipeline's stages: `perturb` (one new object state from a plugin),
//! `perturb_run` (many, in parallel, resumable, sharded) and `state_index`
//! (the record of a run).

pub mod perturb;
pub mod perturb_run;
pub mod state_index;
