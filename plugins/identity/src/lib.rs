//! The 1 Src baseline: the demonstration unchanged, whatever the new state
//! (the states and poses are still checked).

use deformgen_ipc_schemas::export_warp_plugin;
use deformgen_ipc_schemas::plugin::author::{Warp, WarpInput};
use deformgen_warp_math::{Pose, WarpParams, check_states};
use serde::Deserialize;

/// The identity has no options of its own (`[warping.methods.identity]` must be empty).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct Options {}

/// The plugin.
#[derive(Default)]
pub struct Identity;

impl Warp for Identity {
    const NAME: &'static str = "identity";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), String> {
        // The call's parameters are checked, and none is used.
        let _: WarpParams<Options> = input.params()?;
        check_states(input.source, input.target)?;
        for (command, o) in input.trajectory.iter().zip(out.iter_mut()) {
            Pose::from_command(command)?;
            *o = *command;
        }
        Ok(())
    }
}

export_warp_plugin!(Identity);
