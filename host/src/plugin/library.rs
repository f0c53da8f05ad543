//! One loaded plugin library: copied to a fresh path, opened, its vtable's
//! ABI version, record layout and kind checked, and its functions called safely.

use deformgen_ipc_schemas::plugin::abi::{
    ABI_VERSION, AbiLayout, CallStatus, ENTRY_SYMBOL, EntryFn, PerturbRequest, PerturbResponse,
    PlanStep, PluginKind, PluginVTable, RawStr, RawVec, WarpRequest, response, status,
};
use deformgen_ipc_schemas::plugin::author::{PerturbInput, WarpInput};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use thiserror::Error;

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
        /// The library.
        path: PathBuf,
        /// Its kind.
        found: String,
        /// The kind asked for.
        expected: &'static str,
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
}

/// What a perturbation plugin returned.
#[derive(Clone, Debug, PartialEq)]
pub enum PerturbAnswer {
    /// The output buffer holds the edited state (object order).
    Edited,
    /// Gripper motions to execute.
    Plan(Vec<PlanStep>),
}

/// A loaded plugin. Dropping it closes the library (which the C library may
/// keep mapped, for example when the plugin registered thread-local
/// destructors; every load is from a fresh copy, so new code is never
/// shadowed by old code still mapped).
pub struct Plugin {
    vtable: *const PluginVTable,
    name: String,
    version: String,
    kind: PluginKind,
    path: PathBuf,
    // Last: dropped after everything that points into it.
    _library: libloading::Library,
}

// SAFETY: the vtable is immutable static data of the library, which lives as
// long as `self`; plugin functions are pure and take only their arguments.
unsafe impl Send for Plugin {}
// SAFETY: as above.
unsafe impl Sync for Plugin {}

/// Distinguishes the copies this process makes.
static COPIES: AtomicU64 = AtomicU64::new(0);

impl Plugin {
    /// Loads the library at `path` as a `kind` plugin, from a fresh copy in `scratch`.
    pub fn load(path: &Path, kind: PluginKind, scratch: &Path) -> Result<Self, LoadError> {
        let plugin = Self::load_any(path, scratch)?;
        if plugin.kind != kind {
            return Err(LoadError::WrongKind {
                path: path.into(),
                found: plugin.kind.name().into(),
                expected: kind.name(),
            });
        }
        Ok(plugin)
    }

    /// Loads the library at `path` as whichever kind of plugin it is, from
    /// a fresh copy in `scratch`: one load that reads the kind.
    pub fn load_any(path: &Path, scratch: &Path) -> Result<Self, LoadError> {
        if !path.is_file() {
            return Err(LoadError::NotFound {
                path: path.into(),
                hint: String::new(),
            });
        }
        let stem = path
            .file_stem()
            .map_or("plugin".into(), |s| s.to_string_lossy().into_owned());
        let copy = scratch.join(format!(
            "{stem}-{}-{}{}",
            std::process::id(),
            COPIES.fetch_add(1, Ordering::Relaxed),
            std::env::consts::DLL_SUFFIX
        ));
        std::fs::copy(path, &copy).map_err(|source| LoadError::Copy {
            from: path.into(),
            to: copy.clone(),
            source,
        })?;
        // SAFETY: loading runs the library's initialisers; plugins are code
        // the user chose to run, and ours have none beyond Rust's.
        let opened = unsafe { libloading::Library::new(&copy) };
        // The mapping stays valid without the file; a failed load leaves no copy behind.
        let _ = std::fs::remove_file(&copy);
        let library = opened.map_err(|e| LoadError::Open {
            path: path.into(),
            reason: e.to_string(),
        })?;
        // SAFETY: the symbol's type is the ABI's entry type.
        let entry = unsafe { library.get::<EntryFn>(ENTRY_SYMBOL) }
            .map_err(|_| LoadError::NoEntry { path: path.into() })?;
        // SAFETY: calling the entry has no preconditions.
        let vtable = unsafe { entry() };
        if vtable.is_null() {
            return Err(LoadError::NullVTable { path: path.into() });
        }
        // SAFETY: the first two fields are fixed by every ABI version.
        let (abi_version, code) = unsafe { ((*vtable).abi_version, (*vtable).kind) };
        if abi_version != ABI_VERSION {
            return Err(LoadError::AbiVersion {
                path: path.into(),
                found: abi_version,
                expected: ABI_VERSION,
            });
        }
        // SAFETY: the third field is fixed from version 3 on, which was just checked.
        let layout = unsafe { (*vtable).layout };
        if layout != AbiLayout::CURRENT {
            return Err(LoadError::AbiLayout {
                path: path.into(),
                found: layout,
                expected: AbiLayout::CURRENT,
            });
        }
        let Some(kind) = PluginKind::from_code(code) else {
            return Err(LoadError::UnknownKind {
                path: path.into(),
                code,
            });
        };
        // SAFETY: same ABI version, so the layout is ours; strings are static in the library.
        let (name, version) = unsafe {
            (
                (*vtable).name.to_string_lossy(),
                (*vtable).version.to_string_lossy(),
            )
        };
        Ok(Self {
            vtable,
            name,
            version,
            kind,
            path: path.into(),
            _library: library,
        })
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

    /// The library it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn label(&self) -> String {
        format!("{} {}", self.name, self.version)
    }

    fn vtable(&self) -> &PluginVTable {
        // SAFETY: checked non-null and of our ABI at load; lives as long as the library.
        unsafe { &*self.vtable }
    }

    /// Turns a status into a result, freeing its message in the plugin.
    fn check(&self, status: CallStatus) -> Result<(), CallError> {
        // SAFETY: the message is the plugin's, live until freed below.
        let message = String::from_utf8_lossy(unsafe { status.message.as_slice() }).into_owned();
        // SAFETY: handed back once to the library that made it.
        unsafe { (self.vtable().free_message)(status.message) };
        let plugin = self.label();
        match status.code {
            status::OK => Ok(()),
            status::ERROR => Err(CallError::Failed { plugin, message }),
            status::PANIC => Err(CallError::Panicked { plugin, message }),
            code => Err(CallError::BadAnswer {
                plugin,
                problem: format!("unknown status code {code}"),
            }),
        }
    }

    /// Asks a perturbation plugin for one state. `out` holds the source
    /// positions on entry and the edited ones after an `Edited` answer.
    pub fn perturb(
        &self,
        call: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<PerturbAnswer, CallError> {
        let bad = |problem: String| CallError::BadAnswer {
            plugin: self.label(),
            problem,
        };
        let Some(perturb) = self.vtable().perturb else {
            return Err(bad("it has no perturb function".into()));
        };
        if call.rest.len() != call.positions.len() || out.len() != call.positions.len() {
            return Err(bad("rest, positions and output differ in length".into()));
        }
        let request = PerturbRequest {
            positions: call.positions.as_ptr(),
            rest: call.rest.as_ptr(),
            particles: call.positions.len(),
            params: RawStr::new(call.params),
            seed: call.seed,
            index: call.index,
            grasp: call.grasp,
            table_height: call.table_height,
        };
        let mut answer = PerturbResponse {
            kind: 0,
            plan: RawVec::empty(),
        };
        // SAFETY: the request's slices and `out` hold `particles` entries and outlive the call.
        let status = unsafe { perturb(&request, out.as_mut_ptr(), &mut answer) };
        // The plan goes back to be freed on every path, an error's included.
        // SAFETY: the plan is the plugin's, live until freed below.
        let plan = unsafe { answer.plan.as_slice() }.to_vec();
        // SAFETY: handed back once to the library that made it.
        unsafe { (self.vtable().free_plan)(answer.plan) };
        self.check(status)?;
        match answer.kind {
            response::EDITED => Ok(PerturbAnswer::Edited),
            response::PLAN => Ok(PerturbAnswer::Plan(plan)),
            kind => Err(bad(format!("unknown response kind {kind}"))),
        }
    }

    /// Asks a warp plugin to transfer `input.trajectory`; `out` receives it
    /// (as many frames, holding the input trajectory on entry).
    pub fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), CallError> {
        let bad = |problem: String| CallError::BadAnswer {
            plugin: self.label(),
            problem,
        };
        let Some(warp) = self.vtable().warp else {
            return Err(bad("it has no warp function".into()));
        };
        if input.source.len() != input.target.len() {
            return Err(bad(format!(
                "not called: the source state has {} particles and the target {}",
                input.source.len(),
                input.target.len()
            )));
        }
        if out.len() != input.trajectory.len() {
            return Err(bad(
                "not called: the output and the trajectory differ in length".into(),
            ));
        }
        let request = WarpRequest {
            source: input.source.as_ptr(),
            target: input.target.as_ptr(),
            particles: input.source.len(),
            trajectory: input.trajectory.as_ptr(),
            frames: input.trajectory.len(),
            params: RawStr::new(input.params),
        };
        // SAFETY: the request's slices and `out` hold their lengths and outlive the call.
        let status = unsafe { warp(&request, out.as_mut_ptr()) };
        self.check(status)
    }
}
