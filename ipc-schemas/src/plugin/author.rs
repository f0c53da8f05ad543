//! Writing a plugin in plain Rust: implement [`Perturb`] and call
//! [`export_perturb_plugin!`](crate::export_perturb_plugin), or implement
//! [`Warp`] and call [`export_warp_plugin!`](crate::export_warp_plugin). The shims here
//! turn the ABI's raw records into slices, catch every panic and return it
//! as an error with its message.

use std::panic::{AssertUnwindSafe, catch_unwind};

use super::abi::{
    ABI_VERSION, AbiLayout, CallStatus, PerturbRequest, PerturbResponse, PlanStep, PluginKind,
    PluginVTable, RawStr, RawVec, WarpRequest, response, status,
};

/// What a perturbation plugin sees of one job. The slices are the host's
/// memory, borrowed for the call; nothing of the simulator is visible.
#[derive(Clone, Copy, Debug)]
pub struct PerturbInput<'a> {
    /// The source state's particle positions.
    pub positions: &'a [[f32; 3]],
    /// The object's rest positions.
    pub rest: &'a [[f32; 3]],
    /// The strategy's parameters, a JSON object.
    pub params: &'a str,
    /// The state's seed.
    pub seed: u64,
    /// The state's index in the run.
    pub index: u64,
    /// Tool centre point at the grasp (metres).
    pub grasp: [f32; 3],
    /// Height of the table top (metres).
    pub table_height: f32,
}

impl PerturbInput<'_> {
    /// The parameters read into `T`, or a message naming the problem.
    pub fn params<T: serde::de::DeserializeOwned>(&self) -> Result<T, String> {
        serde_json::from_str(self.params).map_err(|e| format!("bad parameters: {e}"))
    }

    /// The `key` table of the parameters read into `T` (its default when absent).
    fn table<T: serde::de::DeserializeOwned + Default>(&self, key: &str) -> Result<T, String> {
        let mut all: serde_json::Map<String, serde_json::Value> = self.params()?;
        match all.remove(key) {
            None => Ok(T::default()),
            Some(table) => {
                serde_json::from_value(table).map_err(|e| format!("bad parameters: {key}: {e}"))
            }
        }
    }

    /// The strategy's own table (`[strategies.<name>]` of the task), read into `T`.
    pub fn strategy<T: serde::de::DeserializeOwned + Default>(&self) -> Result<T, String> {
        self.table("strategy")
    }

    /// The task's `[augmentation]` table, read into `T`.
    pub fn augmentation<T: serde::de::DeserializeOwned + Default>(&self) -> Result<T, String> {
        self.table("augmentation")
    }
}

/// What a perturbation produced.
#[derive(Clone, Debug, PartialEq)]
pub enum Perturbation {
    /// The positions given to [`Perturb::perturb`] were edited in place.
    Edited,
    /// Gripper motions for the host to execute, one per frame.
    Plan(Vec<PlanStep>),
}

/// A perturbation strategy: a pure function of the input (and its seed).
pub trait Perturb: Default {
    /// The plugin's name.
    const NAME: &'static str;
    /// The plugin's version.
    const VERSION: &'static str;

    /// Makes one state: edits `out` (the source positions on entry) or returns a plan.
    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String>;
}

/// The vtable of plugin `T`, for the export macro.
pub const fn perturb_vtable<T: Perturb>() -> PluginVTable {
    PluginVTable {
        abi_version: ABI_VERSION,
        kind: PluginKind::Perturb.code(),
        layout: AbiLayout::CURRENT,
        name: RawStr::new(T::NAME),
        version: RawStr::new(T::VERSION),
        perturb: Some(perturb_shim::<T>),
        warp: None,
        free_plan,
        free_message,
    }
}

fn failure(code: u32, message: String) -> CallStatus {
    CallStatus {
        code,
        message: RawVec::from_vec(message.into_bytes()),
    }
}

/// A panic's message.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

/// Runs `f`, turning an error or a panic into a [`CallStatus`].
pub fn guarded(f: impl FnOnce() -> Result<(), String>) -> CallStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => CallStatus {
            code: status::OK,
            message: RawVec::empty(),
        },
        Ok(Err(message)) => failure(status::ERROR, message),
        Err(payload) => failure(status::PANIC, panic_message(payload.as_ref())),
    }
}

/// The `extern "C"` face of [`Perturb::perturb`].
///
/// # Safety
/// The host passes a valid request whose slices hold `particles` entries,
/// an output buffer of as many, and a response to fill.
unsafe extern "C" fn perturb_shim<T: Perturb>(
    request: *const PerturbRequest,
    positions_out: *mut [f32; 3],
    response_out: *mut PerturbResponse,
) -> CallStatus {
    guarded(|| {
        // SAFETY: the host guarantees the pointers and lengths (see above).
        let (request, out, response_out) = unsafe {
            let r = &*request;
            (
                r,
                std::slice::from_raw_parts_mut(positions_out, r.particles),
                &mut *response_out,
            )
        };
        // SAFETY: as above, and the params string is valid for the call.
        let input = unsafe {
            PerturbInput {
                positions: std::slice::from_raw_parts(request.positions, request.particles),
                rest: std::slice::from_raw_parts(request.rest, request.particles),
                params: std::str::from_utf8(std::slice::from_raw_parts(
                    request.params.ptr,
                    request.params.len,
                ))
                .map_err(|e| format!("parameters are not UTF-8: {e}"))?,
                seed: request.seed,
                index: request.index,
                grasp: request.grasp,
                table_height: request.table_height,
            }
        };
        let result = T::default().perturb(&input, out)?;
        *response_out = match result {
            Perturbation::Edited => PerturbResponse {
                kind: response::EDITED,
                plan: RawVec::empty(),
            },
            Perturbation::Plan(steps) => PerturbResponse {
                kind: response::PLAN,
                plan: RawVec::from_vec(steps),
            },
        };
        Ok(())
    })
}

/// What a warp plugin sees of one job: the host's memory, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct WarpInput<'a> {
    /// The state the trajectory was recorded on.
    pub source: &'a [[f32; 3]],
    /// The state to transfer it to.
    pub target: &'a [[f32; 3]],
    /// The trajectory, per frame [x, y, z, qw, qx, qy, qz, gripper].
    pub trajectory: &'a [[f32; 8]],
    /// The call's parameters, a JSON object: the host writes
    /// `deformgen_warp_math::WarpParams` (the call's `k`, `decay`,
    /// `rotation` and `preset`, and the task's options for the method
    /// under `method`).
    pub params: &'a str,
}

impl WarpInput<'_> {
    /// The parameters read into `T` (its default for an empty string).
    pub fn params<T: serde::de::DeserializeOwned + Default>(&self) -> Result<T, String> {
        if self.params.trim().is_empty() {
            return Ok(T::default());
        }
        serde_json::from_str(self.params).map_err(|e| format!("bad parameters: {e}"))
    }
}

/// A warping method: a pure function of the two states and the trajectory.
pub trait Warp: Default {
    /// The plugin's name.
    const NAME: &'static str;
    /// The plugin's version.
    const VERSION: &'static str;

    /// Writes the warped trajectory to `out` (the input trajectory on entry).
    fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), String>;
}

/// The vtable of warp plugin `T`, for the export macro.
pub const fn warp_vtable<T: Warp>() -> PluginVTable {
    PluginVTable {
        abi_version: ABI_VERSION,
        kind: PluginKind::Warp.code(),
        layout: AbiLayout::CURRENT,
        name: RawStr::new(T::NAME),
        version: RawStr::new(T::VERSION),
        perturb: None,
        warp: Some(warp_shim::<T>),
        free_plan,
        free_message,
    }
}

/// The `extern "C"` face of [`Warp::warp`].
///
/// # Safety
/// The host passes a valid request whose slices hold `particles` and
/// `frames` entries, and an output of `frames` poses.
unsafe extern "C" fn warp_shim<T: Warp>(
    request: *const WarpRequest,
    out: *mut [f32; 8],
) -> CallStatus {
    guarded(|| {
        // SAFETY: the host guarantees the pointers and lengths (see above).
        let (input, out) = unsafe {
            let r = &*request;
            (
                WarpInput {
                    source: std::slice::from_raw_parts(r.source, r.particles),
                    target: std::slice::from_raw_parts(r.target, r.particles),
                    trajectory: std::slice::from_raw_parts(r.trajectory, r.frames),
                    params: std::str::from_utf8(std::slice::from_raw_parts(
                        r.params.ptr,
                        r.params.len,
                    ))
                    .map_err(|e| format!("parameters are not UTF-8: {e}"))?,
                },
                std::slice::from_raw_parts_mut(out, r.frames),
            )
        };
        T::default().warp(&input, out)
    })
}

unsafe extern "C" fn free_plan(plan: RawVec<PlanStep>) {
    // SAFETY: the host hands back a plan this library made, once.
    drop(unsafe { plan.into_vec() });
}

unsafe extern "C" fn free_message(message: RawVec<u8>) {
    // SAFETY: the host hands back a message this library made, once.
    drop(unsafe { message.into_vec() });
}

/// Exports `$plugin` (a type implementing [`Perturb`]) as this library's
/// plugin: defines the entry symbol returning its vtable.
#[macro_export]
macro_rules! export_perturb_plugin {
    ($plugin:ty) => {
        /// The plugin's entry point: its vtable.
        #[unsafe(no_mangle)]
        pub extern "C" fn deformgen_plugin_entry() -> *const $crate::plugin::abi::PluginVTable {
            static VTABLE: $crate::plugin::abi::PluginVTable =
                $crate::plugin::author::perturb_vtable::<$plugin>();
            &VTABLE
        }
    };
}

/// Exports `$plugin` (a type implementing [`Warp`]) as this library's plugin.
#[macro_export]
macro_rules! export_warp_plugin {
    ($plugin:ty) => {
        /// The plugin's entry point: its vtable.
        #[unsafe(no_mangle)]
        pub extern "C" fn deformgen_plugin_entry() -> *const $crate::plugin::abi::PluginVTable {
            static VTABLE: $crate::plugin::abi::PluginVTable =
                $crate::plugin::author::warp_vtable::<$plugin>();
            &VTABLE
        }
    };
}
