//! `stages.json`: the stages of an experiment that are done, in the order
//! they finished, each with its command and wall time. A stage in it is
//! skipped by a rerun; it is written after every stage, atomically, under a
//! lock (`stages.lock`), so that processes running stages of one
//! experiment side by side (`experiment --only`) lose none of each other's.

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
        let records = read_records(&path)?;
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

    /// Records a finished stage and writes the ledger, with the stages
    /// other processes finished since it was read.
    pub fn finish(&mut self, record: StageRecord) -> Result<(), ExperimentError> {
        let lock_path = self.path.with_extension("lock");
        let lock = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&lock_path)
            .map_err(io_error(&lock_path))?;
        lock.lock().map_err(io_error(&lock_path))?;
        let mut records = read_records(&self.path)?;
        for mine in &self.records {
            if !records.iter().any(|r| r.stage == mine.stage) {
                records.push(mine.clone());
            }
        }
        records.retain(|r| r.stage != record.stage);
        records.push(record);
        write_json(&self.path, &records).map_err(io_error(&self.path))?;
        self.records = records;
        Ok(())
    }
}

/// The records of the ledger file `path` (none when it does not exist).
fn read_records(path: &Path) -> Result<Vec<StageRecord>, ExperimentError> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text)
            .map_err(|e| io_error(path)(format!("not a stage ledger: {e}"))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(io_error(path)(e)),
    }
}
