//! `deformgen bench physics`: simulated frames per second of the push scene
//! for an object, an integrator and a thread count.

use serde::Serialize;
use std::time::Instant;
use thiserror::Error;

use crate::sim::integrator::IntegratorKind;
use crate::sim::object::{ObjectError, ObjectSpec};
use crate::sim::push_scene::{PUSH_SPEED, PushScene};
use crate::sim::rigid_world::RigidWorldError;
use crate::sim::simd::SimdLevel;
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};

/// Why a physics benchmark could not run.
#[derive(Debug, Error)]
pub enum PhysicsBenchError {
    /// The object could not be built.
    #[error(transparent)]
    Object(#[from] ObjectError),
    /// The simulator could not be made.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
    /// The scene could not be made.
    #[error(transparent)]
    World(#[from] RigidWorldError),
    /// The simulation produced NaN or infinite values.
    #[error("the {integrator} simulation of `{task}` produced non-finite values at frame {frame}")]
    Diverged {
        /// The object.
        task: String,
        /// The integrator.
        integrator: IntegratorKind,
        /// The frame.
        frame: usize,
    },
}

/// What one benchmark run measured.
#[derive(Clone, Debug, Serialize)]
pub struct PhysicsBenchResult {
    /// The object's name.
    pub task: String,
    /// The integrator.
    pub integrator: IntegratorKind,
    /// Worker threads.
    pub threads: usize,
    /// The SIMD level of the kernels.
    pub simd: SimdLevel,
    /// Particles.
    pub particles: usize,
    /// Springs.
    pub springs: usize,
    /// Sub-steps per frame.
    pub substeps: usize,
    /// Frames timed.
    pub frames: usize,
    /// Wall time of the timed frames (s).
    pub seconds: f64,
    /// Simulated 30 Hz frames per wall-clock second.
    pub frames_per_s: f64,
    /// Wall time of a whole sub-step (springs, contacts, everything) per spring (ns).
    pub ns_per_spring_substep: f64,
}

/// Runs the push scene for `warmup` untimed frames, then `frames` timed ones.
pub fn run(
    object: &ObjectSpec,
    config: SimulatorConfig,
    warmup: usize,
    frames: usize,
) -> Result<PhysicsBenchResult, PhysicsBenchError> {
    let body = object.build()?;
    let mut sim = Simulator::new(config)?;
    let mut scene = PushScene::new(body, PUSH_SPEED)?;
    let diverged = |frame| PhysicsBenchError::Diverged {
        task: object.name.clone(),
        integrator: config.integrator,
        frame,
    };
    for frame in 0..warmup {
        scene.advance(&mut sim);
        if !scene.state.is_finite() {
            return Err(diverged(frame));
        }
    }
    let start = Instant::now();
    for frame in 0..frames {
        scene.advance(&mut sim);
        if !scene.state.is_finite() {
            return Err(diverged(warmup + frame));
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let springs = scene.body.springs().len();
    Ok(PhysicsBenchResult {
        task: object.name.clone(),
        integrator: config.integrator,
        threads: sim.threads(),
        simd: sim.simd(),
        particles: scene.body.len(),
        springs,
        substeps: sim.substeps(),
        frames,
        seconds,
        frames_per_s: frames as f64 / seconds,
        ns_per_spring_substep: seconds * 1e9 / (frames * sim.substeps() * springs) as f64,
    })
}
