//! One stage of an experiment run as a `deformgen` command of its own (the
//! binary that runs the experiment), its output appended to
//! `logs/<stage>.log`, so that every stage is a command a user can rerun,
//! read and resume by hand.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

use super::ledger::StageRecord;
use super::{ExperimentError, io_error};

/// The folder of the stages' logs in an experiment.
pub const LOGS_DIR: &str = "logs";
/// The variable the commands' `--plugins` default to.
const PLUGINS_ENV: &str = "DEFORMGEN_PLUGINS";
/// Lines of a failed stage's log quoted in its error.
const TAIL_LINES: usize = 12;

/// How the stages' commands are run.
#[derive(Clone, Debug)]
pub struct Runner {
    /// The `deformgen` binary.
    pub exe: PathBuf,
    /// The assets folder every command is given.
    pub assets: PathBuf,
    /// The experiment folder (the commands' logs go to its `logs/`).
    pub root: PathBuf,
    /// The plugin folder the commands load from, as `DEFORMGEN_PLUGINS`
    /// (`None`: theirs by default, the one holding the binary).
    pub plugins: Option<PathBuf>,
}

impl Runner {
    /// Runs `deformgen --assets A <args>` for stage `stage` (with
    /// `DEFORMGEN_PLUGINS` set when `plugins` is); its record, or the
    /// stage's error with the tail of its log.
    pub fn run(&self, stage: &str, args: &[String]) -> Result<StageRecord, ExperimentError> {
        let logs = self.root.join(LOGS_DIR);
        std::fs::create_dir_all(&logs).map_err(io_error(&logs))?;
        let log_path = logs.join(format!("{}.log", stage.replace([' ', '/', '@'], "-")));
        let log_error = io_error::<std::io::Error>(&log_path);
        let mut log = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&log_path)
            .map_err(&log_error)?;
        let mut command = Command::new(&self.exe);
        let mut env = String::new();
        if let Some(plugins) = &self.plugins {
            command.env(PLUGINS_ENV, plugins);
            env = format!("{PLUGINS_ENV}={} ", plugins.display());
        }
        writeln!(log, "$ {env}deformgen {}", args.join(" ")).map_err(&log_error)?;
        let started = Instant::now();
        let status = command
            .arg("--assets")
            .arg(&self.assets)
            .args(args)
            .stdin(Stdio::null())
            .stdout(log.try_clone().map_err(&log_error)?)
            .stderr(log.try_clone().map_err(&log_error)?)
            .status()
            .map_err(|e| ExperimentError::Spawn {
                stage: stage.into(),
                detail: format!("{}: {e}", self.exe.display()),
            })?;
        if !status.success() {
            return Err(ExperimentError::Stage {
                stage: stage.into(),
                status: status.to_string(),
                tail: tail(&log_path),
                log: log_path,
            });
        }
        Ok(StageRecord {
            stage: stage.into(),
            command: args.to_vec(),
            wall_s: started.elapsed().as_secs_f64(),
        })
    }
}

/// The last lines of a log.
fn tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(TAIL_LINES)..].join("\n")
}
