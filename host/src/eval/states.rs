//! The start states of an evaluation: the demo's own, or those of a
//! perturbation folder (a `perturb` output, or a dataset split's `states/`).

use std::path::{Path, PathBuf};
use thiserror::Error;

use crate::episode::demo::{Demo, DemoError};
use crate::pipeline::state_index::read_written;
use crate::sim::body::{BodyError, ParticleState};
use crate::sim::particle_file::{ParticleFileError, read_particles};
use crate::task::spec::Task;

/// The word for the demo's own start state.
pub const SOURCE: &str = "source";

/// Why the start states could not be loaded.
#[derive(Debug, Error)]
pub enum StatesError {
    /// The demonstration, or its start state for this task, could not be read.
    #[error(transparent)]
    Demo(#[from] DemoError),
    /// The folder has no readable state index.
    #[error(
        "--states {spec}: no state index; give a folder written by `perturb`, a dataset split with a states/ folder, or `{SOURCE}`"
    )]
    Index {
        /// The `--states` value.
        spec: String,
        /// What reading the index gave.
        #[source]
        source: std::io::Error,
    },
    /// A state file could not be read.
    #[error(transparent)]
    File(#[from] ParticleFileError),
    /// A state file does not fit the task's object.
    #[error("{}", path.display())]
    Object {
        /// The file.
        path: PathBuf,
        /// How it does not fit.
        #[source]
        source: BodyError,
    },
    /// The index lists no written state.
    #[error("--states {0}: the index lists no written state")]
    Empty(String),
}

/// The states named by `spec`: [`SOURCE`] for the demo's initial state
/// (read from `demo_file`), or a folder holding `index.jsonl` (or a
/// `states/` folder that does), in index order with their indices.
pub fn load_states(
    task: &Task,
    spec: &str,
    demo_file: &Path,
) -> Result<Vec<(u64, ParticleState)>, StatesError> {
    if spec == SOURCE {
        let demo = Demo::from_file(demo_file)?;
        let state = demo.initial_state_for(demo_file, &task.spec.name, &task.body)?;
        return Ok(vec![(0, state)]);
    }
    let given = Path::new(spec);
    let dir = match given.join("index.jsonl").is_file() {
        true => given.to_path_buf(),
        false => given.join("states"),
    };
    let index = read_written(&dir).map_err(|source| StatesError::Index {
        spec: spec.into(),
        source,
    })?;
    let mut states = Vec::new();
    for (i, entry) in index {
        let Some(file) = entry.file else { continue };
        let path = dir.join(&file);
        let positions = read_particles(&path)?;
        let state = task
            .body
            .state_from_original_order(&positions)
            .map_err(|source| StatesError::Object { path, source })?;
        states.push((i, state));
    }
    if states.is_empty() {
        return Err(StatesError::Empty(spec.into()));
    }
    Ok(states)
}
