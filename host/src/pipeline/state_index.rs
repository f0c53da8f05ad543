//! The record of a perturbation run: `index.jsonl` beside the state files,
//! one JSON line per finished job. Reopening it keeps the lines of states
//! that were written and drops failed or torn ones, so a rerun redoes
//! exactly what is missing.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::analysis::plausibility::Plausibility;
use crate::io::atomic::{WriteError, remove_leftovers, write_json_lines};
use crate::plugin::Plugin;

/// The record's file name in a perturbation run's folder.
pub const INDEX_FILE: &str = "index.jsonl";

/// The plugin that made a state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PluginId {
    /// Its name.
    pub name: String,
    /// Its version.
    pub version: String,
}

impl PluginId {
    /// The name and version of `plugin`.
    pub fn of(plugin: &Plugin) -> Self {
        Self {
            name: plugin.name().to_string(),
            version: plugin.version().to_string(),
        }
    }
}

/// One line of `index.jsonl`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    /// The state's index.
    pub index: u64,
    /// Its seed.
    pub seed: u64,
    /// The strategy as asked for on the command line.
    pub strategy: String,
    /// The plugin that ran.
    pub plugin: PluginId,
    /// The parameters it was given.
    pub parameters: serde_json::Value,
    /// The state file, when the job succeeded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// The measures of the state.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plausibility: Option<Plausibility>,
    /// Whether the measures are within the stated bounds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plausible: Option<bool>,
    /// `edited` or `plan`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub answer: Option<String>,
    /// Frames simulated.
    #[serde(default)]
    pub frames: usize,
    /// Plan steps dropped as out of the arm's reach.
    #[serde(default)]
    pub dropped_steps: usize,
    /// Wall time of the job (seconds).
    pub wall_time_s: f64,
    /// Why the job failed, when it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// The state file of index `i`.
pub fn state_file(index: u64) -> String {
    format!("state_{index:06}.npy")
}

/// The entries of `dir/index.jsonl` whose state file exists, by index
/// (failed, torn and dangling lines left out). Reads only.
pub fn read_written(dir: &Path) -> std::io::Result<BTreeMap<u64, Entry>> {
    let text = std::fs::read_to_string(dir.join(INDEX_FILE))?;
    let mut done = BTreeMap::new();
    for line in text.lines() {
        let Ok(entry) = serde_json::from_str::<Entry>(line) else {
            continue;
        };
        let written = entry
            .file
            .as_ref()
            .is_some_and(|f| entry.error.is_none() && dir.join(f).is_file());
        if written {
            done.insert(entry.index, entry);
        }
    }
    Ok(done)
}

/// The source state a run started from, written beside its states.
pub const SOURCE_FILE: &str = "source.npy";

/// An open `index.jsonl`, appended to as jobs finish.
pub struct StateIndex {
    path: PathBuf,
    file: std::fs::File,
    done: BTreeMap<u64, Entry>,
}

impl StateIndex {
    /// Opens (or creates) the index of folder `dir`, keeping only entries
    /// whose state file exists, and removing temporaries of a killed run.
    pub fn open(dir: &Path) -> Result<Self, WriteError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| WriteError::Io { path, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        remove_leftovers(dir, "state_").map_err(io(dir))?;
        remove_leftovers(dir, "index.jsonl").map_err(io(dir))?;
        let path = dir.join("index.jsonl");
        let done = match read_written(dir) {
            Ok(done) => done,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => BTreeMap::new(),
            Err(e) => return Err(io(&path)(e)),
        };
        let kept: Vec<&Entry> = done.values().collect();
        write_json_lines(&path, &kept)?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(io(&path))?;
        Ok(Self { path, file, done })
    }

    /// The folder of the index and its states.
    pub fn folder(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new("."))
    }

    /// Whether state `index` is already written.
    pub fn is_done(&self, index: u64) -> bool {
        self.done.contains_key(&index)
    }

    /// The entries of written states, by index.
    pub fn done(&self) -> &BTreeMap<u64, Entry> {
        &self.done
    }

    /// Appends `entry` as one line, flushed to disk.
    pub fn append(&mut self, entry: Entry) -> Result<(), WriteError> {
        let line = serde_json::to_string(&entry).expect("entries serialise");
        let io = |source| WriteError::Io {
            path: self.path.clone(),
            source,
        };
        self.file
            .write_all(format!("{line}\n").as_bytes())
            .map_err(io)?;
        self.file.sync_data().map_err(io)?;
        if entry.error.is_none() {
            self.done.insert(entry.index, entry);
        }
        Ok(())
    }
}
