//! A plugin ready to call, wherever it runs: a library loaded into the
//! host, or a process reached over its iceoryx2 service. Jobs call both
//! the same way.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::{PerturbInput, WarpInput};

use super::error::{CallError, LoadError};
use super::library::Library;
use crate::ipc::plugin_client::{Described, PluginConnection};

/// What a perturbation plugin returned: the output buffer holds the
/// edited state (object order), or gripper motions to execute. The same
/// answer an author's plugin gives, whichever side of the ABI or the
/// process boundary it comes from.
pub use deformgen_ipc_schemas::plugin::author::Perturbation as PerturbAnswer;

enum Backend {
    Library(Library),
    Process {
        connection: Arc<PluginConnection>,
        instance: u64,
    },
}

/// A plugin of known kind, name and version.
pub struct Plugin {
    name: String,
    version: String,
    kind: PluginKind,
    origin: String,
    backend: Backend,
}

impl Plugin {
    /// Loads the library at `path` as a `kind` plugin, from a fresh copy in `scratch`.
    pub fn load(path: &Path, kind: PluginKind, scratch: &Path) -> Result<Self, LoadError> {
        let plugin = Self::load_any(path, scratch)?;
        plugin.expect_kind(kind)?;
        Ok(plugin)
    }

    /// Loads the library at `path` as whichever kind of plugin it is, from
    /// a fresh copy in `scratch`: one load that reads the kind.
    pub fn load_any(path: &Path, scratch: &Path) -> Result<Self, LoadError> {
        let (library, (kind, name, version)) = Library::open(path, scratch)?;
        Ok(Self {
            name,
            version,
            kind,
            origin: path.display().to_string(),
            backend: Backend::Library(library),
        })
    }

    /// Reaches the process serving `service`, each call allowed `timeout`.
    pub fn connect(service: &str, timeout: Duration) -> Result<Self, LoadError> {
        let connection = Arc::new(PluginConnection::connect(service, timeout)?);
        let described = connection
            .describe()
            .map_err(|source| LoadError::Describe {
                service: service.into(),
                source,
            })?;
        Ok(Self::of_process(connection, described))
    }

    /// The plugin that `described` says serves `connection`.
    pub fn of_process(connection: Arc<PluginConnection>, described: Described) -> Self {
        Self {
            name: described.identity.name,
            version: described.identity.version,
            kind: described.identity.kind,
            origin: format!("iox2 service {}", connection.service()),
            backend: Backend::Process {
                connection,
                instance: described.instance,
            },
        }
    }

    /// Refuses a plugin of another kind than `kind`.
    pub fn expect_kind(&self, kind: PluginKind) -> Result<(), LoadError> {
        if self.kind != kind {
            return Err(LoadError::WrongKind {
                path: self.origin.clone().into(),
                found: self.kind.name().into(),
                expected: kind.name(),
            });
        }
        Ok(())
    }

    /// The plugin's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The plugin's version.
    pub fn version(&self) -> &str {
        &self.version
    }

    /// Its kind.
    pub fn kind(&self) -> PluginKind {
        self.kind
    }

    /// Where it runs: the library's path, or the process's service.
    pub fn origin(&self) -> &str {
        &self.origin
    }

    /// The process connection and the instance that answered last, for a process plugin.
    pub fn process(&self) -> Option<(&Arc<PluginConnection>, u64)> {
        match &self.backend {
            Backend::Library(_) => None,
            Backend::Process {
                connection,
                instance,
            } => Some((connection, *instance)),
        }
    }

    fn label(&self) -> String {
        format!("{} {}", self.name, self.version)
    }

    /// Asks a perturbation plugin for one state. `out` holds the source
    /// positions on entry and the edited ones after an `Edited` answer.
    pub fn perturb(
        &self,
        call: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<PerturbAnswer, CallError> {
        if call.rest.len() != call.positions.len() || out.len() != call.positions.len() {
            return Err(self.not_called("rest, positions and output differ in length".into()));
        }
        match &self.backend {
            Backend::Library(library) => library.perturb(&self.label(), call, out),
            Backend::Process { connection, .. } => connection
                .perturb(call, out)
                .map(|(_, answer)| answer)
                .map_err(|f| CallError::of_process(self.label(), f)),
        }
    }

    /// Asks a warp plugin to transfer `input.trajectory`; `out` receives it
    /// (as many frames, holding the input trajectory on entry).
    pub fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), CallError> {
        if input.source.len() != input.target.len() {
            return Err(self.not_called(format!(
                "the source state has {} particles and the target {}",
                input.source.len(),
                input.target.len()
            )));
        }
        if out.len() != input.trajectory.len() {
            return Err(self.not_called("the output and the trajectory differ in length".into()));
        }
        match &self.backend {
            Backend::Library(library) => library.warp(&self.label(), input, out),
            Backend::Process { connection, .. } => connection
                .warp(input, out)
                .map(|_| ())
                .map_err(|f| CallError::of_process(self.label(), f)),
        }
    }

    /// The error of a call refused before it reached the plugin.
    fn not_called(&self, problem: String) -> CallError {
        CallError::BadAnswer {
            plugin: self.label(),
            problem: format!("not called: {problem}"),
        }
    }
}
