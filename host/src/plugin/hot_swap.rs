//! A plugin that follows its library file: between two jobs, if the file
//! changed, the new build is loaded from a fresh copy and replaces the old.
//! A job holds the plugin it started with to its end, so it never sees half
//! of each; a build that fails to load leaves the old one in place.

use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};

use super::library::{LoadError, Plugin};

/// What identifies one build of a library file on disk.
#[derive(Clone, Debug, PartialEq, Eq)]
struct FileStamp {
    len: u64,
    modified: Option<std::time::SystemTime>,
    #[cfg(unix)]
    inode: u64,
}

impl FileStamp {
    fn of(path: &Path) -> Option<Self> {
        let meta = std::fs::metadata(path).ok()?;
        Some(Self {
            len: meta.len(),
            modified: meta.modified().ok(),
            #[cfg(unix)]
            inode: std::os::unix::fs::MetadataExt::ino(&meta),
        })
    }
}

/// What changed when a job asked for the plugin.
#[derive(Debug)]
pub enum Refresh {
    /// The same build as before.
    Unchanged,
    /// A new build was loaded; the previous version is given.
    Swapped {
        /// The version replaced.
        previous: String,
    },
    /// The file changed but the new build did not load; the old one stays.
    Kept(LoadError),
}

struct Current {
    plugin: Arc<Plugin>,
    stamp: Option<FileStamp>,
}

/// A plugin kept in step with its library file.
pub struct HotPlugin {
    path: PathBuf,
    kind: PluginKind,
    scratch: tempfile::TempDir,
    current: Mutex<Current>,
}

impl HotPlugin {
    /// Loads the library at `path` as a `kind` plugin.
    pub fn load(path: &Path, kind: PluginKind) -> Result<Self, LoadError> {
        Self::open(path, Some(kind))
    }

    /// Loads the library at `path` as whichever kind it is; its rebuilds
    /// must keep that kind.
    pub fn load_any(path: &Path) -> Result<Self, LoadError> {
        Self::open(path, None)
    }

    fn open(path: &Path, kind: Option<PluginKind>) -> Result<Self, LoadError> {
        let scratch = tempfile::Builder::new()
            .prefix("deformgen-plugins-")
            .tempdir()
            .map_err(|source| LoadError::Copy {
                from: path.into(),
                to: std::env::temp_dir(),
                source,
            })?;
        let stamp = FileStamp::of(path);
        let plugin = Arc::new(match kind {
            Some(kind) => Plugin::load(path, kind, scratch.path())?,
            None => Plugin::load_any(path, scratch.path())?,
        });
        Ok(Self {
            path: path.into(),
            kind: plugin.kind(),
            scratch,
            current: Mutex::new(Current { plugin, stamp }),
        })
    }

    /// The plugin for the next job: the newest build that loads.
    pub fn for_next_job(&self) -> (Arc<Plugin>, Refresh) {
        let mut current = self.current.lock().unwrap_or_else(PoisonError::into_inner);
        let stamp = FileStamp::of(&self.path);
        if stamp.is_none() || stamp == current.stamp {
            return (current.plugin.clone(), Refresh::Unchanged);
        }
        match Plugin::load(&self.path, self.kind, self.scratch.path()) {
            Ok(plugin) => {
                let previous = current.plugin.version().to_string();
                *current = Current {
                    plugin: Arc::new(plugin),
                    stamp,
                };
                (current.plugin.clone(), Refresh::Swapped { previous })
            }
            Err(e) => {
                // Not retried until the file changes again.
                current.stamp = stamp;
                (current.plugin.clone(), Refresh::Kept(e))
            }
        }
    }

    /// The library file followed.
    pub fn path(&self) -> &Path {
        &self.path
    }
}
