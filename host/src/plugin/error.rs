//! Why a plugin could not be loaded, and why one of its calls failed,
//! for libraries and processes alike.

use std::path::PathBuf;
use thiserror::Error;

use crate::ipc::plugin_client::{CallFailure, ConnectError};
use deformgen_ipc_schemas::plugin::abi::AbiLayout;

/// Why a plugin could not be loaded.
#[derive(Debug, Error)]
pub enum LoadError {
    /// No library file where the name or path points.
    #[error("no plugin library at {path}{hint}")]
    NotFound {
        /// Where it was looked for.
        path: PathBuf,
        /// What to do about it.
        hint: String,
    },
    /// The library could not be copied to its load path.
    #[error("cannot copy plugin {from} to {to}: {source}")]
    Copy {
        /// The library.
        from: PathBuf,
        /// The copy.
        to: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The dynamic loader refused the library.
    #[error("cannot load plugin {path}: {reason}")]
    Open {
        /// The library.
        path: PathBuf,
        /// What the loader said.
        reason: String,
    },
    /// The library does not export the entry symbol.
    #[error(
        "{path} is not a deformgen plugin: it exports no `deformgen_plugin_entry` (write the plugin with deformgen_ipc_schemas::export_perturb_plugin!)"
    )]
    NoEntry {
        /// The library.
        path: PathBuf,
    },
    /// The entry returned no vtable.
    #[error("plugin {path}: its entry returned no vtable")]
    NullVTable {
        /// The library.
        path: PathBuf,
    },
    /// The plugin was built against another ABI version.
    #[error(
        "plugin {path} was built for plugin ABI version {found}, but this host speaks version {expected}; rebuild the plugin against this deformgen-ipc-schemas"
    )]
    AbiVersion {
        /// The library.
        path: PathBuf,
        /// Its ABI version.
        found: u32,
        /// This host's.
        expected: u32,
    },
    /// The plugin's ABI records differ from this host's under the same version.
    #[error(
        "plugin {path} was built with other ABI records than this host under the same version ({found} in the plugin; {expected} in this host); rebuild the plugin against this deformgen-ipc-schemas"
    )]
    AbiLayout {
        /// The library.
        path: PathBuf,
        /// Its records' sizes.
        found: AbiLayout,
        /// This host's.
        expected: AbiLayout,
    },
    /// The vtable's kind code is none this host knows.
    #[error(
        "plugin {path} declares kind code {code}, which is neither `perturb` nor `warp`; rebuild it against this deformgen-ipc-schemas"
    )]
    UnknownKind {
        /// The library.
        path: PathBuf,
        /// The code it declares.
        code: u32,
    },
    /// The plugin is of another kind than the job needs.
    #[error("plugin {path} is a `{found}` plugin, but a `{expected}` plugin was asked for")]
    WrongKind {
        /// The library or the process's service.
        path: PathBuf,
        /// Its kind.
        found: String,
        /// The kind asked for.
        expected: &'static str,
    },
    /// The plugin's name is not one a plugin can have.
    #[error("{0}")]
    Name(String),
    /// The plugin process could not be reached.
    #[error(transparent)]
    Connect(#[from] ConnectError),
    /// The plugin process did not say who it is.
    #[error("plugin process on '{service}' did not describe itself: {source}")]
    Describe {
        /// The service.
        service: String,
        /// Why.
        source: CallFailure,
    },
}

/// Why a plugin call failed. The plugin stays loaded and usable.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum CallError {
    /// The plugin returned an error.
    #[error("plugin {plugin} failed: {message}")]
    Failed {
        /// `name version`.
        plugin: String,
        /// Its message.
        message: String,
    },
    /// The plugin panicked (caught inside it).
    #[error("plugin {plugin} panicked: {message}")]
    Panicked {
        /// `name version`.
        plugin: String,
        /// The panic's message.
        message: String,
    },
    /// The plugin answered something the ABI does not allow.
    #[error("plugin {plugin} answered badly: {problem}")]
    BadAnswer {
        /// `name version`.
        plugin: String,
        /// What was wrong.
        problem: String,
    },
    /// The plugin's process is gone: it died, stopped serving, or the transport failed.
    #[error("plugin {plugin} is gone: {detail}")]
    Gone {
        /// `name version`.
        plugin: String,
        /// What happened.
        detail: String,
    },
    /// The plugin's process did not answer in time.
    #[error(
        "plugin {plugin} gave no answer within {ms} ms (it hangs or is too slow; see --plugin-timeout-ms)"
    )]
    Timeout {
        /// `name version`.
        plugin: String,
        /// The time allowed.
        ms: u64,
    },
}

impl CallError {
    /// The error of plugin `plugin` (`name version`) for a process call's `failure`.
    pub fn of_process(plugin: String, failure: CallFailure) -> Self {
        match failure {
            CallFailure::Gone(detail) => Self::Gone { plugin, detail },
            CallFailure::Timeout(ms) => Self::Timeout { plugin, ms },
            CallFailure::Malformed(problem) => Self::BadAnswer { plugin, problem },
            CallFailure::Failed(message) => Self::Failed { plugin, message },
            CallFailure::Panicked(message) => Self::Panicked { plugin, message },
        }
    }
}
