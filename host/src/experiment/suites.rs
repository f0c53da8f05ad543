//! The test suites every policy of an experiment is evaluated on, each a
//! folder `suites/<name>` with the start states (`states/`, as `eval
//! --states` reads them) and `suite.json` (where they came from, how many).
//! A suite without states is written too, and reported as empty.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use super::{ExperimentError, io_error, read_json};
use crate::io::atomic::write_json;
use crate::pipeline::state_index::read_written;

/// The folder of the suites in an experiment.
pub const SUITES_DIR: &str = "suites";
/// A suite's description file.
pub const SUITE_FILE: &str = "suite.json";

/// A test suite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Suite {
    /// Held-out dynamics states whose DG synthesis succeeded (the paper's Table 1).
    DgTest,
    /// Held-out rigid-grid states (the paper's rigid-only test set).
    SmgTest,
    /// Held-out dynamics states whose DG synthesis failed (the paper's hard samples).
    Hard,
}

impl Suite {
    /// Every suite, in the table's order.
    pub const ALL: [Suite; 3] = [Suite::DgTest, Suite::SmgTest, Suite::Hard];

    /// Its folder name.
    pub fn name(self) -> &'static str {
        match self {
            Suite::DgTest => "dg-test",
            Suite::SmgTest => "smg-test",
            Suite::Hard => "hard",
        }
    }

    /// The suite of folder name `name`.
    pub fn from_name(name: &str) -> Option<Suite> {
        Suite::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// What `suite.json` says.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteInfo {
    /// The suite.
    pub suite: Suite,
    /// The states in it.
    pub states: usize,
    /// The folder its states were copied from, relative to the experiment.
    pub from: PathBuf,
}

/// Writes suite `suite` of experiment `root` from the states in
/// `root/from` (a dataset split or the hard samples; absent or empty for
/// an empty suite), replacing what was there.
pub fn write_suite(root: &Path, suite: Suite, from: &Path) -> Result<SuiteInfo, ExperimentError> {
    let dir = root.join(SUITES_DIR).join(suite.name());
    let io = io_error::<std::io::Error>;
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(io(&dir))?;
    }
    let source = root.join(from).join("states");
    let written = read_written(&source).map_or(0, |states| states.len());
    let target = dir.join("states");
    std::fs::create_dir_all(&target).map_err(io(&target))?;
    if written > 0 {
        for entry in std::fs::read_dir(&source).map_err(io(&source))? {
            let entry = entry.map_err(io(&source))?;
            if entry.file_type().map_err(io(&source))?.is_file() {
                let to = target.join(entry.file_name());
                std::fs::copy(entry.path(), &to).map_err(io(&to))?;
            }
        }
    }
    let info = SuiteInfo {
        suite,
        states: written,
        from: from.to_path_buf(),
    };
    let file = dir.join(SUITE_FILE);
    write_json(&file, &info).map_err(io_error(&file))?;
    Ok(info)
}

/// The description of suite folder `dir`.
pub fn read_suite(dir: &Path) -> Result<SuiteInfo, ExperimentError> {
    let file = dir.join(SUITE_FILE);
    if !file.is_file() {
        return Err(ExperimentError::NotASuite(dir.into()));
    }
    read_json(&file)
}
