//! The pipeline's stages: `perturb` (one new object state from a plugin),
//! `perturb_run` (many, in parallel, resumable, sharded), `state_index`
//! and `run_inputs` (the record of a run), `synthesis` (a demonstration
//! transferred to a new state by a warp plugin, in phases), `warp_run`
//! (a trajectory for every state of a run), `record_episode` (one episode
//! replayed and staged), `reference_check` (episodes executed again by a
//! reference integrator), `assemble` (the datasets) and `generate` (all of
//! it in one run folder); `work_queue` runs items on a set of workers.

pub mod approach;
pub mod assemble;
pub mod generate;
pub mod perturb;
pub mod perturb_run;
pub mod preset;
pub mod progress;
pub mod record_episode;
pub mod reference_check;
pub mod run_inputs;
pub mod state_index;
pub mod synthesis;
pub mod trajectory_gap;
pub mod warp_run;
pub mod work_queue;
