//! `stages.json`: the stages of an experiment that are done, in the order
//! they finished, each with its command and wall time. A stage in it is
//! skipped by a rerun; it is written after every stage, atomically.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::{ExperimentError, io_error};
use crate::io::atomic::write_json;

/// The ledger's file in an experiment.
pub const LEDGER_FILE: &str = "stages.json";

/// A finished stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageRecord {
    /// Its name, e.g. `generate dg` or `eval dg on dg-test`.
    pub stage: String,
    /// The `deformgen` arguments it ran (empty for the driver's own stages).
    pub command: Vec<String>,
    /// Wall time of the run that finished it (seconds; a stage resumed after
    /// a kill counts from its resumption).
    pub wall_s: f64,
}

/// The finished stages of one experiment.
#[derive(Debug)]
pub struct Ledger {
    path: PathBuf,
    records: Vec<StageRecord>,
}

impl Ledger {
    /// The ledger of experiment `root` (empty when there is none yet).
    pub fn open(root: &Path) -> Result<Self, ExperimentError> {
        let path = root.join(LEDGER_FILE);
        let records = match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map_err(|e| io_error(&path)(format!("not a stage ledger: {e}")))?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(io_error(&path)(e)),
        };
        Ok(Self { path, records })
    }

    /// Whether stage `stage` is done.
    pub fn done(&self, stage: &str) -> bool {
        self.records.iter().any(|r| r.stage == stage)
    }

    /// The finished stages, in order.
    pub fn records(&self) -> &[StageRecord] {
        &self.records
    }

    /// Records a finished stage and writes the ledger.
    pub fn finish(&mut self, record: StageRecord) -> Result<(), ExperimentError> {
        self.records.push(record);
        write_json(&self.path, &self.records).map_err(io_error(&self.path))
    }
}
