//! `inputs.json` of a states folder: a digest of everything a perturbation
//! run starts from (the task file, the object at rest, at the
//! demonstration's first frame and at its grasp, the integrator), so that
//! a rerun into the folder, or another run copying its states, can tell
//! whether they were made from the same inputs. The seed, strategy, plugin
//! and parameters are each state's own, in `index.jsonl`.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::perturb::Source;
use crate::io::atomic::{WriteError, write_json};
use crate::sim::simulator::SimulatorConfig;

/// Why a folder's `inputs.json` could not be read.
#[derive(Debug, Error)]
pub enum InputsReadError {
    /// The file is there but cannot be read.
    #[error("cannot read {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What reading it gave.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a states folder's inputs.
    #[error("{} is not a states folder's inputs", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What parsing it gave.
        #[source]
        source: serde_json::Error,
    },
}

/// The file in a states folder.
pub const INPUTS_FILE: &str = "inputs.json";

/// What the states of a folder were made from.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunInputs {
    /// The task's name, for people reading the file.
    pub task: String,
    /// The integrator's name, for people reading the file.
    pub integrator: String,
    /// SHA-1 (hex) of the task, the source's positions and the integrator.
    pub digest: String,
}

impl RunInputs {
    /// The inputs of a run from `source` on `simulator` (its thread
    /// count left out: the states do not depend on it).
    pub fn of(source: &Source, simulator: &SimulatorConfig) -> Self {
        let mut hash = sha1_smol::Sha1::new();
        let spec = serde_json::to_vec(&source.task.spec).expect("task specs serialise");
        hash.update(&spec);
        let substeps = simulator
            .substeps
            .unwrap_or(simulator.integrator.default_substeps());
        hash.update(simulator.integrator.name().as_bytes());
        hash.update(&(substeps as u64).to_le_bytes());
        for points in [&source.rest, &source.initial] {
            for p in points.iter() {
                p.iter().for_each(|c| hash.update(&c.to_le_bytes()));
            }
        }
        let grasp = &source.at_grasp.state;
        for p in grasp.x.iter().chain(&grasp.v) {
            p.to_array()
                .iter()
                .for_each(|c| hash.update(&c.to_le_bytes()));
        }
        source
            .grasp_command
            .iter()
            .for_each(|c| hash.update(&c.to_le_bytes()));
        hash.update(&(source.grasp_frame as u64).to_le_bytes());
        Self {
            task: source.task.spec.name.clone(),
            integrator: simulator.integrator.name().into(),
            digest: hash.digest().to_string(),
        }
    }

    /// The inputs recorded in states folder `dir`: `None` when it records
    /// none (a new folder, or one written before the file existed).
    pub fn read(dir: &Path) -> Result<Option<Self>, InputsReadError> {
        let path = dir.join(INPUTS_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|source| InputsReadError::Parse { path, source }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(source) => Err(InputsReadError::Read { path, source }),
        }
    }

    /// Records these inputs in states folder `dir`.
    pub fn write(&self, dir: &Path) -> Result<(), WriteError> {
        write_json(&dir.join(INPUTS_FILE), self)
    }
}
