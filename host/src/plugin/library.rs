//! One plugin library: copied to a fresh path, opened, its vtable's ABI
//! version, record layout and kind checked, and its functions called safely.

use deformgen_ipc_schemas::plugin::abi::{
    ABI_VERSION, AbiLayout, CallStatus, ENTRY_SYMBOL, EntryFn, PerturbRequest, PerturbResponse,
    PluginKind, PluginVTable, RawStr, RawVec, WarpRequest, response, status,
};
use deformgen_ipc_schemas::plugin::author::{PerturbInput, Perturbation, WarpInput};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use super::error::{CallError, LoadError};

/// A loaded plugin library. Dropping it closes the library (which the C
/// library may keep mapped, for example when the plugin registered
/// thread-local destructors; every load is from a fresh copy, so new code
/// is never shadowed by old code still mapped).
pub struct Library {
    vtable: *const PluginVTable,
    // Last: dropped after everything that points into it.
    _library: libloading::Library,
}

/// What a library says it is: its kind, name and version.
pub type Declared = (PluginKind, String, String);

// SAFETY: the vtable is immutable static data of the library, which lives as
// long as `self`; plugin functions are pure and take only their arguments.
unsafe impl Send for Library {}
// SAFETY: as above.
unsafe impl Sync for Library {}

/// Distinguishes the copies this process makes.
static COPIES: AtomicU64 = AtomicU64::new(0);

impl Library {
    /// Opens the library at `path`, from a fresh copy in `scratch`, and
    /// reads what it declares.
    pub fn open(path: &Path, scratch: &Path) -> Result<(Self, Declared), LoadError> {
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
        Ok((
            Self {
                vtable,
                _library: library,
            },
            (kind, name, version),
        ))
    }

    fn vtable(&self) -> &PluginVTable {
        // SAFETY: checked non-null and of our ABI at load; lives as long as the library.
        unsafe { &*self.vtable }
    }

    /// Turns a status into a result, freeing its message in the plugin.
    fn check(&self, plugin: &str, status: CallStatus) -> Result<(), CallError> {
        // SAFETY: the message is the plugin's, live until freed below.
        let message = String::from_utf8_lossy(unsafe { status.message.as_slice() }).into_owned();
        // SAFETY: handed back once to the library that made it.
        unsafe { (self.vtable().free_message)(status.message) };
        let plugin = plugin.to_string();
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

    /// Asks the perturbation plugin (labelled `plugin` in errors) for one
    /// state; the lengths are checked by the caller ([`super::Plugin`]).
    pub fn perturb(
        &self,
        plugin: &str,
        call: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, CallError> {
        let bad = |problem: String| CallError::BadAnswer {
            plugin: plugin.to_string(),
            problem,
        };
        let Some(perturb) = self.vtable().perturb else {
            return Err(bad("it has no perturb function".into()));
        };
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
        self.check(plugin, status)?;
        match answer.kind {
            response::EDITED => Ok(Perturbation::Edited),
            response::PLAN => Ok(Perturbation::Plan(plan)),
            kind => Err(bad(format!("unknown response kind {kind}"))),
        }
    }

    /// Asks the warp plugin (labelled `plugin` in errors) to transfer
    /// `input.trajectory` into `out`; the lengths are checked by the caller.
    pub fn warp(
        &self,
        plugin: &str,
        input: &WarpInput<'_>,
        out: &mut [[f32; 8]],
    ) -> Result<(), CallError> {
        let bad = |problem: String| CallError::BadAnswer {
            plugin: plugin.to_string(),
            problem,
        };
        let Some(warp) = self.vtable().warp else {
            return Err(bad("it has no warp function".into()));
        };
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
        self.check(plugin, status)
    }
}
