//! Plugins: naming one (a library by name or path, or a process as
//! `iox2:NAME`), loading a library from a fresh copy with its ABI version
//! and kind checked (`library`) or reaching a process over iceoryx2
//! (`handle`), and following either as it is rebuilt or replaced
//! (`hot_swap`).

pub mod error;
pub mod handle;
pub mod hot_swap;
pub mod library;

pub use error::{CallError, LoadError};
pub use handle::{PerturbAnswer, Plugin};

use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::ipc::plugin_client::plugin_service;

/// The host run a command joins unless told (`--run`).
pub const DEFAULT_RUN: &str = "default";

/// How a process plugin is named on the command line: `iox2:NAME`.
pub const PROCESS_PREFIX: &str = "iox2:";

/// Where a plugin runs.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PluginRef {
    /// A library file, loaded into the host.
    Library(PathBuf),
    /// A process serving `deformgen/<run>/plugin/<name>`.
    Process {
        /// The name it serves under.
        name: String,
        /// Its service.
        service: String,
    },
}

impl PluginRef {
    /// Reads `text`: `iox2:NAME` for the process serving NAME in run `run`,
    /// otherwise a library name in `dir` or a path (see [`resolve`]).
    pub fn parse(text: &str, dir: &Path, run: &str) -> Result<Self, String> {
        match text.strip_prefix(PROCESS_PREFIX) {
            Some("") => Err(format!(
                "`{text}` names no process: write {PROCESS_PREFIX}NAME, the name given to `plugin-host --as` or to the Python server"
            )),
            Some(name) => Ok(Self::Process {
                name: name.into(),
                service: plugin_service(run, name),
            }),
            None => Ok(Self::Library(resolve(text, dir))),
        }
    }
}

/// How the host treats a process plugin.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProcessOptions {
    /// The longest a call may take.
    pub timeout: Duration,
    /// How long a run waits for a process to come back under the name
    /// once its process is gone, before it stops.
    pub wait: Duration,
}

/// The longest a call to a plugin process may take unless told (milliseconds).
pub const DEFAULT_TIMEOUT_MS: u64 = 60_000;
/// How long a run waits for a gone plugin process unless told (milliseconds).
pub const DEFAULT_WAIT_MS: u64 = 30_000;

impl Default for ProcessOptions {
    fn default() -> Self {
        Self {
            timeout: Duration::from_millis(DEFAULT_TIMEOUT_MS),
            wait: Duration::from_millis(DEFAULT_WAIT_MS),
        }
    }
}

/// The library file of plugin `name` in `dir`: `dynamics` is
/// `libdeformgen_plugin_dynamics.so` on Linux. A name with a folder or the
/// platform's library suffix is taken as a path.
pub fn resolve(name: &str, dir: &Path) -> PathBuf {
    let path = Path::new(name);
    if path.components().count() > 1 || name.ends_with(std::env::consts::DLL_SUFFIX) {
        return path.into();
    }
    dir.join(format!(
        "{}deformgen_plugin_{}{}",
        std::env::consts::DLL_PREFIX,
        name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    ))
}

/// The default plugin folder: the one holding the running executable, where
/// `cargo build --workspace` puts the plugin libraries.
pub fn default_dir() -> PathBuf {
    std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf))
        .unwrap_or_else(|| PathBuf::from("."))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn process_names_and_libraries_are_told_apart() {
        let dir = Path::new("/p");
        assert_eq!(
            PluginRef::parse("iox2:numpy-warp", dir, "r1").unwrap(),
            PluginRef::Process {
                name: "numpy-warp".into(),
                service: "deformgen/r1/plugin/numpy-warp".into()
            }
        );
        assert!(matches!(
            PluginRef::parse("dynamics", dir, "r1").unwrap(),
            PluginRef::Library(p) if p.ends_with(format!("{}deformgen_plugin_dynamics{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX))
        ));
        assert!(
            PluginRef::parse("iox2:", dir, "r1")
                .unwrap_err()
                .contains("iox2:NAME")
        );
    }
}
