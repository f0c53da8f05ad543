//! `bench plugins`: what a call costs through a plugin process (the Rust
//! runner or Python) against the same call in process, for a warp of the
//! benchmark sheet and a perturbation of it.

use std::time::{Duration, Instant};

use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::{PerturbInput, WarpInput};
use serde::Serialize;

use super::ipc::percentile;
use super::warp::{states, trajectory};
use crate::pipeline::synthesis::Method;
use crate::plugin::Plugin;
use crate::task::spec::{Decay, RotationMode};

/// One plugin on one path.
#[derive(Clone, Debug, Serialize)]
pub struct PluginCalls {
    /// `warp` or `perturb`.
    pub kind: String,
    /// The plugin's name.
    pub plugin: String,
    /// `in-process`, `plugin-host` (the Rust runner) or `python`.
    pub path: String,
    /// Particles of each state.
    pub particles: usize,
    /// Frames of the trajectory (warps).
    pub frames: usize,
    /// Timed calls.
    pub calls: usize,
    /// Median wall time of one call (microseconds).
    pub p50_us: f64,
    /// 99th percentile (microseconds).
    pub p99_us: f64,
}

/// The two calls of the benchmark: a warp of `frames` over a sheet of
/// `particles`, and a perturbation of the sheet.
pub struct Workload {
    source: Vec<[f32; 3]>,
    target: Vec<[f32; 3]>,
    trajectory: Vec<[f32; 8]>,
    warp_params: String,
}

impl Workload {
    /// The benchmark sheet of `particles` and a trajectory of `frames`.
    pub fn new(particles: usize, frames: usize) -> Self {
        let (source, target) = states(particles);
        Self {
            source,
            target,
            trajectory: trajectory(frames),
            warp_params: Method::default().params(
                Some(5),
                Decay::Exponential { rate: 0.02 },
                RotationMode::Yaw,
            ),
        }
    }

    /// Times `warmup + calls` calls of `plugin` (its kind's call) on `path`.
    pub fn time(
        &self,
        plugin: &Plugin,
        path: &str,
        calls: usize,
        warmup: usize,
    ) -> Result<PluginCalls, String> {
        let kind = plugin.kind();
        let mut samples = Vec::with_capacity(calls);
        let mut warped = self.trajectory.clone();
        let mut edited = self.source.clone();
        for i in 0..warmup + calls {
            let started = Instant::now();
            match kind {
                PluginKind::Warp => {
                    let input = WarpInput {
                        source: &self.source,
                        target: &self.target,
                        trajectory: &self.trajectory,
                        params: &self.warp_params,
                    };
                    plugin.warp(&input, &mut warped).map(|_| ())
                }
                PluginKind::Perturb => {
                    let call = PerturbInput {
                        positions: &self.source,
                        rest: &self.source,
                        params: "{}",
                        seed: i as u64,
                        index: i as u64,
                        grasp: [0.45, 0.0, 0.05],
                        table_height: 0.0,
                    };
                    plugin.perturb(&call, &mut edited).map(|_| ())
                }
            }
            .map_err(|e| e.to_string())?;
            if i >= warmup {
                samples.push(started.elapsed());
            }
        }
        Ok(PluginCalls {
            kind: kind.name().into(),
            plugin: plugin.name().into(),
            path: path.into(),
            particles: self.source.len(),
            frames: if kind == PluginKind::Warp {
                self.trajectory.len()
            } else {
                0
            },
            calls,
            p50_us: percentile(&mut samples, 0.5),
            p99_us: percentile(&mut samples, 0.99),
        })
    }
}

/// How long a process may take to answer one benchmark call.
pub const CALL_TIMEOUT: Duration = Duration::from_secs(30);
