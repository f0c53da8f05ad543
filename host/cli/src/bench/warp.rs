//! The warp benchmark: microseconds per trajectory of each warp method, on
//! a constructed bent sheet of N particles and a trajectory of T frames.

use deformgen_ipc_schemas::plugin::author::WarpInput;
use serde::Serialize;
use std::time::Instant;

use crate::pipeline::synthesis::Method;
use crate::plugin::Plugin;
use crate::task::spec::{Decay, RotationMode};

/// What one method measured.
#[derive(Clone, Debug, Serialize)]
pub struct WarpBenchResult {
    /// The method.
    pub method: String,
    /// Nearest particles (`N` for all).
    pub k: String,
    /// Particles.
    pub particles: usize,
    /// Frames.
    pub frames: usize,
    /// Median wall time of one whole trajectory (microseconds).
    pub median_us: f64,
}

/// A square sheet of `n` particles with a fold, and the same sheet bent further.
pub fn states(n: usize) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let side = (n as f64).sqrt().ceil() as usize;
    let point = |k: usize, bend: f32| {
        let (i, j) = (
            (k % side) as f32 / side as f32,
            (k / side) as f32 / side as f32,
        );
        let (x, y) = (0.3 + 0.3 * i, -0.15 + 0.3 * j);
        [x + 0.02 * bend * j, y, 0.01 + bend * 0.05 * (3.0 * i).sin()]
    };
    (
        (0..n).map(|k| point(k, 1.0)).collect(),
        (0..n).map(|k| point(k, 1.6)).collect(),
    )
}

/// A trajectory of `frames` over the sheet, the tool pointing down.
pub fn trajectory(frames: usize) -> Vec<[f32; 8]> {
    (0..frames)
        .map(|t| {
            let s = t as f32 / frames.max(2) as f32;
            [
                0.3 + 0.3 * s,
                -0.1 + 0.2 * s,
                0.05 + 0.1 * s,
                0.0,
                1.0,
                0.0,
                0.0,
                1.0,
            ]
        })
        .collect()
}

/// Times `plugin` on `repeats` warps of the benchmark input with `k` nearest (all when `None`).
pub fn bench(
    plugin: &Plugin,
    k: Option<usize>,
    particles: usize,
    frames: usize,
    repeats: usize,
) -> Result<WarpBenchResult, String> {
    let (source, target) = states(particles);
    let trajectory = trajectory(frames);
    let params = Method::default().params(k, Decay::Exponential { rate: 0.02 }, RotationMode::Yaw);
    let input = WarpInput {
        source: &source,
        target: &target,
        trajectory: &trajectory,
        params: &params,
    };
    let mut out = trajectory.clone();
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats.max(1) {
        let started = Instant::now();
        plugin.warp(&input, &mut out).map_err(|e| e.to_string())?;
        times.push(started.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_unstable_by(f64::total_cmp);
    Ok(WarpBenchResult {
        method: plugin.name().to_string(),
        k: k.map_or("N".into(), |k| k.to_string()),
        particles,
        frames,
        median_us: times[times.len() / 2],
    })
}
