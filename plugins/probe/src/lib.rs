//! A plugin for the host's tests. Its version, ABI version and kind are set
//! when it is built (`DEFORMGEN_PROBE_VERSION`, `DEFORMGEN_PROBE_ABI`,
//! `DEFORMGEN_PROBE_KIND`), so tests can build a newer, an incompatible or a
//! wrong-kind library. It shifts the state by 1 mm along x per index,
//! touches a thread-local with a destructor on every call (the unloading
//! pitfall), and fails or panics on the indices its parameters name.

use deformgen_ipc_schemas::plugin::abi::{PluginKind, PluginVTable};
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation, perturb_vtable};
use serde::Deserialize;
use std::cell::Cell;

#[derive(Debug, Default, Deserialize)]
#[serde(default)]
struct Faults {
    /// Returns an error on this index.
    fail_index: Option<u64>,
    /// Panics on this index.
    panic_index: Option<u64>,
}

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

static VTABLE: PluginVTable = {
    let mut vtable = perturb_vtable::<Probe>();
    if let Some(abi) = option_env!("DEFORMGEN_PROBE_ABI") {
        vtable.abi_version = parse_u32(abi);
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
