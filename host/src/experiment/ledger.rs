//! `stages.json`: the stages of an experiment that are done, in the order
//! they finished, each with its command and wall time. A stage in it is
//! skipped by a rerun unless it is stale: run with another command, or
//! finished before a stage it needs was run again. It is written after
//! every stage, atomically, under a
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

    /// Whether stage `stage` finished once, stale or not.
    pub fn has(&self, stage: &str) -> bool {
        self.wall_s(stage).is_some()
    }

    /// The wall time stage `stage` took when it last finished.
    pub fn wall_s(&self, stage: &str) -> Option<f64> {
        self.records
            .iter()
            .find(|r| r.stage == stage)
            .map(|r| r.wall_s)
    }

    /// Whether stage `stage` is done: finished (with `command`, when
    /// given) after every stage of `after` that finished.
    pub fn done(&self, stage: &str, command: Option<&[String]>, after: &[String]) -> bool {
        let at = |name: &str| self.records.iter().position(|r| r.stage == name);
        let Some(finished) = at(stage) else {
            return false;
        };
        let same_command = command.is_none_or(|c| self.records[finished].command == c);
        same_command && after.iter().all(|a| at(a).is_none_or(|a| a < finished))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn record(stage: &str, command: &[&str]) -> StageRecord {
        StageRecord {
            stage: stage.into(),
            command: command.iter().map(|c| c.to_string()).collect(),
            wall_s: 1.0,
        }
    }

    #[test]
    fn a_stage_is_stale_once_its_command_changes_or_what_it_needs_runs_again() {
        let root = std::env::temp_dir().join(format!("ledger-{}", std::process::id()));
        std::fs::create_dir_all(&root).unwrap();
        let mut ledger = Ledger::open(&root).unwrap();
        let data = ["generate", "--states", "30"].map(String::from);
        let after = ["generate dg".to_string()];
        ledger
            .finish(record("generate dg", &["generate", "--states", "30"]))
            .unwrap();
        ledger.finish(record("train dg", &["train"])).unwrap();
        assert!(ledger.done("generate dg", Some(&data), &[]));
        assert!(ledger.done("train dg", None, &after));
        assert!(!ledger.done("eval dg", None, &[]), "never finished");
        let other = ["generate", "--states", "31"].map(String::from);
        assert!(!ledger.done("generate dg", Some(&other), &[]));
        // The data run again: the policy trained on the old data is stale.
        ledger
            .finish(record("generate dg", &["generate", "--states", "31"]))
            .unwrap();
        assert!(ledger.done("generate dg", Some(&other), &[]));
        assert!(!ledger.done("train dg", None, &after));
        assert!(ledger.has("train dg"), "stale, not gone");
        // A stage that needs one never run (nothing to train) is not held back.
        assert!(ledger.done("generate dg", None, &["train src".into()]));
        // Read back from the file, the same.
        let read = Ledger::open(&root).unwrap();
        assert!(!read.done("train dg", None, &after));
        std::fs::remove_dir_all(&root).unwrap();
    }
}
