//! A plugin that follows its library file or its process: between two
//! jobs, if the file changed, the new build is loaded from a fresh copy
//! and replaces the old; if another process took the name over, it serves
//! the next job. A job holds the plugin it started with to its end, so it
//! never sees half of each; a build that fails to load leaves the old one
//! in place. When a plugin process is gone, the next job waits for one to
//! come back under the name, for as long as [`ProcessOptions::wait`] says.

use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use super::{LoadError, Plugin, PluginRef, ProcessOptions};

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
    /// The file changed but the new build did not load, or the process
    /// that took the name over is of another kind; the old one stays.
    Kept(LoadError),
    /// The plugin's process is gone and none came back in time; the run stops.
    Lost(String),
}

/// What a run tells its user when a job finds the plugin swapped.
pub fn swapped_note(from: &str, to: &str) -> String {
    format!("plugin swapped: version {from} -> {to}")
}

/// What a run tells its user when a new build did not load.
pub fn kept_note(why: &str) -> String {
    format!("new plugin build not loaded, keeping the old: {why}")
}

struct Current {
    plugin: Arc<Plugin>,
    stamp: Option<FileStamp>,
}

/// What is followed.
enum Followed {
    File {
        path: PathBuf,
        scratch: tempfile::TempDir,
    },
    Process(ProcessOptions),
}

/// A plugin kept in step with its library file or its process.
pub struct HotPlugin {
    followed: Followed,
    kind: PluginKind,
    current: Mutex<Current>,
}

impl HotPlugin {
    /// Loads the plugin `reference` names as a `kind` plugin (any kind when
    /// `None`; its rebuilds and replacements must keep that kind).
    pub fn open(
        reference: &PluginRef,
        kind: Option<PluginKind>,
        options: ProcessOptions,
    ) -> Result<Self, LoadError> {
        match reference {
            PluginRef::Library(path) => Self::load_file(path, kind),
            PluginRef::Process { service, .. } => {
                let plugin = Plugin::connect(service, options.timeout)?;
                if let Some(kind) = kind {
                    plugin.expect_kind(kind)?;
                }
                Ok(Self {
                    followed: Followed::Process(options),
                    kind: plugin.kind(),
                    current: Mutex::new(Current {
                        plugin: Arc::new(plugin),
                        stamp: None,
                    }),
                })
            }
        }
    }

    /// Loads the library at `path` as a `kind` plugin.
    pub fn load(path: &Path, kind: PluginKind) -> Result<Self, LoadError> {
        Self::load_file(path, Some(kind))
    }

    fn load_file(path: &Path, kind: Option<PluginKind>) -> Result<Self, LoadError> {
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
            kind: plugin.kind(),
            followed: Followed::File {
                path: path.into(),
                scratch,
            },
            current: Mutex::new(Current { plugin, stamp }),
        })
    }

    /// The plugin for the next job: the newest build that loads, or the
    /// process serving the name now.
    pub fn for_next_job(&self) -> (Arc<Plugin>, Refresh) {
        let mut current = self.current.lock().unwrap_or_else(PoisonError::into_inner);
        let (path, scratch) = match &self.followed {
            Followed::File { path, scratch } => (path, scratch),
            Followed::Process(options) => return self.follow_process(&mut current, options.wait),
        };
        let stamp = FileStamp::of(path);
        if stamp.is_none() || stamp == current.stamp {
            return (current.plugin.clone(), Refresh::Unchanged);
        }
        match Plugin::load(path, self.kind, scratch.path()) {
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

    /// Asks the name's process who serves it now, waiting up to `wait`
    /// for one when it is gone.
    fn follow_process(&self, current: &mut Current, wait: Duration) -> (Arc<Plugin>, Refresh) {
        let (connection, instance) = current
            .plugin
            .process()
            .map(|(c, i)| (c.clone(), i))
            .expect("a followed process has a connection");
        let started = Instant::now();
        let described = loop {
            match connection.describe() {
                Ok(described) => break described,
                Err(e) if started.elapsed() >= wait => {
                    let why = format!(
                        "the plugin process on '{}' is gone ({e}) and none came back within {} ms; start one under the name and rerun (states already written are kept, failed ones are retried)",
                        connection.service(),
                        wait.as_millis()
                    );
                    return (current.plugin.clone(), Refresh::Lost(why));
                }
                Err(_) => std::thread::sleep(Duration::from_millis(20)),
            }
        };
        if described.instance == instance {
            return (current.plugin.clone(), Refresh::Unchanged);
        }
        let replacement = Plugin::of_process(connection, described);
        if let Err(e) = replacement.expect_kind(self.kind) {
            return (current.plugin.clone(), Refresh::Kept(e));
        }
        let previous = current.plugin.version().to_string();
        current.plugin = Arc::new(replacement);
        (current.plugin.clone(), Refresh::Swapped { previous })
    }

    /// The plugin a listing shows: the newest build of a library, the
    /// process last seen serving the name (without waiting for it).
    pub fn listed(&self) -> Arc<Plugin> {
        match self.followed {
            Followed::File { .. } => self.for_next_job().0,
            Followed::Process(_) => self
                .current
                .lock()
                .unwrap_or_else(PoisonError::into_inner)
                .plugin
                .clone(),
        }
    }

    /// Where the plugin runs: the library file followed, or the process's service.
    pub fn origin(&self) -> String {
        self.current
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .plugin
            .origin()
            .to_string()
    }
}
