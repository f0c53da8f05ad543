//! A plugin for the host's tests. Its version, ABI version, record layout
//! and kind are set when it is built (`DEFORMGEN_PROBE_VERSION`,
//! `DEFORMGEN_PROBE_ABI`, `DEFORMGEN_PROBE_LAYOUT`, `DEFORMGEN_PROBE_KIND`),
//! so tests can build a newer, an incompatible (by version or by layout) or
//! a wrong-kind library. It shifts the state by 1 mm along x per index,
//! touches a thread-local with a destructor on every call (the unloading
//! pitfall), and fails or panics on the indices its parameters name (or
//! fails after filling in a plan, counting the plans the host frees, or
//! holds a call until its standard input speaks or closes, for tests that act mid-run).

use deformgen_ipc_schemas::plugin::abi::{
    AbiLayout, CallStatus, PerturbRequest, PerturbResponse, PlanStep, PluginKind, PluginVTable,
    RawVec,
};
use deformgen_ipc_schemas::plugin::author::{
    Perturb, PerturbInput, Perturbation, guarded, perturb_vtable,
};
use serde::Deserialize;
use std::cell::Cell;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicU64, Ordering};

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Faults {
    /// Returns an error on this index.
    fail_index: Option<u64>,
    /// Panics on this index.
    panic_index: Option<u64>,
    /// Fills in a plan and then reports an error on this index.
    plan_then_fail_index: Option<u64>,
    /// Reports, as its error, how many plans the host has handed back to free.
    report_frees_index: Option<u64>,
    /// Holds this index's call: writes [`HOLDING`] and the index on the
    /// process's standard error, then blocks until a byte or the end of its
    /// standard input arrives, so a test acts while the call is known to
    /// be running, and a test that dies lets it go.
    gate_index: Option<u64>,
}

/// What a held call writes to standard error before it waits.
const HOLDING: &str = "probe: holding index";

/// Marks the plan that [`probe_perturb`] turns into an error after it is filled in.
const FAIL_AFTER_PLAN: f32 = -1.0;

/// Plans handed back to [`counting_free_plan`].
static PLANS_FREED: AtomicU64 = AtomicU64::new(0);

/// Has a destructor, so keeping one in a thread-local registers it with the C library.
struct Calls(Cell<u64>);

impl Drop for Calls {
    fn drop(&mut self) {
        std::hint::black_box(self.0.get());
    }
}

thread_local! {
    static CALLS: Calls = const { Calls(Cell::new(0)) };
}

/// The plugin.
#[derive(Default)]
pub struct Probe;

impl Perturb for Probe {
    const NAME: &'static str = "probe";
    const VERSION: &'static str = match option_env!("DEFORMGEN_PROBE_VERSION") {
        Some(v) => v,
        None => "1",
    };

    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String> {
        CALLS.with(|c| c.0.set(c.0.get() + 1));
        let faults = input.strategy::<Faults>()?;
        if faults.fail_index == Some(input.index) {
            return Err(format!("asked to fail on index {}", input.index));
        }
        if faults.panic_index == Some(input.index) {
            panic!("asked to panic on index {}", input.index);
        }
        if faults.gate_index == Some(input.index) {
            let mut stderr = std::io::stderr().lock();
            writeln!(stderr, "{HOLDING} {}", input.index)
                .and_then(|()| stderr.flush())
                .map_err(|e| format!("cannot say the call is held: {e}"))?;
            drop(stderr);
            // A byte or the end of the input opens the gate; either is fine.
            let _ = std::io::stdin().read(&mut [0u8; 1]);
        }
        if faults.report_frees_index == Some(input.index) {
            return Err(format!(
                "plans freed: {}",
                PLANS_FREED.load(Ordering::SeqCst)
            ));
        }
        if faults.plan_then_fail_index == Some(input.index) {
            let step = PlanStep {
                translation: [0.0; 3],
                yaw: 0.0,
                gripper: FAIL_AFTER_PLAN,
            };
            return Ok(Perturbation::Plan(vec![step; 4]));
        }
        for (o, p) in out.iter_mut().zip(input.positions) {
            *o = [p[0] + 0.001 * input.index as f32, p[1], p[2]];
        }
        Ok(Perturbation::Edited)
    }
}

const fn parse_u32(s: &str) -> u32 {
    let bytes = s.as_bytes();
    let mut value = 0u32;
    let mut k = 0;
    while k < bytes.len() {
        value = value * 10 + (bytes[k] - b'0') as u32;
        k += 1;
    }
    value
}

/// The author crate's functions, which the probe's own wrap.
const AUTHORED: PluginVTable = perturb_vtable::<Probe>();

/// The authored perturbation, except that a plan marked [`FAIL_AFTER_PLAN`]
/// is left in the response and the call reports an error: a plugin that
/// fails after filling in its answer.
///
/// # Safety
/// As the ABI's perturbation function.
unsafe extern "C" fn probe_perturb(
    request: *const PerturbRequest,
    positions_out: *mut [f32; 3],
    response: *mut PerturbResponse,
) -> CallStatus {
    let authored = AUTHORED.perturb.expect("the probe perturbs");
    // SAFETY: the host's arguments, passed on unchanged.
    let status = unsafe { authored(request, positions_out, response) };
    // SAFETY: the response is the host's, filled in by the call above.
    let plan = unsafe { (*response).plan.as_slice() };
    if plan.first().is_some_and(|s| s.gripper == FAIL_AFTER_PLAN) {
        return guarded(|| Err("asked to fail after filling in a plan".into()));
    }
    status
}

/// Frees a plan through the author crate, counting it.
unsafe extern "C" fn counting_free_plan(plan: RawVec<PlanStep>) {
    if !plan.ptr.is_null() {
        PLANS_FREED.fetch_add(1, Ordering::SeqCst);
    }
    // SAFETY: the host hands back a plan this library made, once.
    unsafe { (AUTHORED.free_plan)(plan) }
}

static VTABLE: PluginVTable = {
    let mut vtable = perturb_vtable::<Probe>();
    vtable.perturb = Some(probe_perturb);
    vtable.free_plan = counting_free_plan;
    if let Some(abi) = option_env!("DEFORMGEN_PROBE_ABI") {
        vtable.abi_version = parse_u32(abi);
    }
    if option_env!("DEFORMGEN_PROBE_LAYOUT").is_some() {
        vtable.layout = AbiLayout {
            // The request with one more field, as a plugin built against a
            // changed deformgen-ipc-schemas of the same version has it.
            perturb_request: size_of::<(PerturbRequest, u64)>() as u32,
            ..AbiLayout::CURRENT
        };
    }
    if let Some(kind) = option_env!("DEFORMGEN_PROBE_KIND")
        && let b"warp" = kind.as_bytes()
    {
        vtable.kind = PluginKind::Warp.code();
    }
    vtable
};

/// The entry point, written out (not by the export macro) to apply the build-time settings.
#[unsafe(no_mangle)]
pub extern "C" fn deformgen_plugin_entry() -> *const PluginVTable {
    &VTABLE
}
