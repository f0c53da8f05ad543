//! Simulating one scene: the frame loop every scene runs, the divergence
//! check after each frame, and why a scene could not be run.

use thiserror::Error;

use crate::sim::body::{Body, ParticleState};
use crate::sim::integrator::IntegratorKind;
use crate::sim::rigid_world::RigidWorld;
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};

/// Why a fidelity comparison could not be made.
#[derive(Debug, Error)]
pub enum FidelityError {
    /// A scene cannot be set up for this object, or its run failed.
    #[error("scene {scene}: {why}")]
    Scene {
        /// The scene.
        scene: &'static str,
        /// What went wrong.
        why: String,
    },
    /// An integrator produced a non-finite position.
    #[error(
        "scene {scene}: {integrator} diverged at frame {frame}; try more sub-steps (--substeps) or check the object's stiffness"
    )]
    Diverged {
        /// The scene.
        scene: &'static str,
        /// The integrator.
        integrator: IntegratorKind,
        /// The frame (from 0).
        frame: usize,
    },
    /// The simulator could not be made.
    #[error("cannot make the simulator: {0}")]
    Simulator(#[from] SimulatorError),
    /// The demo or perturb scene was asked for without what it needs.
    #[error("scene {scene} needs {what}")]
    Missing {
        /// The scene.
        scene: &'static str,
        /// What it needs.
        what: &'static str,
    },
}

/// Fails with [`FidelityError::Diverged`] when `state` holds a non-finite position.
pub fn check_finite(
    scene: &'static str,
    config: SimulatorConfig,
    frame: usize,
    state: &ParticleState,
) -> Result<(), FidelityError> {
    if state.is_finite() {
        Ok(())
    } else {
        Err(FidelityError::Diverged {
            scene,
            integrator: config.integrator,
            frame,
        })
    }
}

/// Simulates `frames` frames of `body` with `config`, calling `drive(frame,
/// world)` before each frame and `watch(frame, state)` after it.
#[allow(clippy::too_many_arguments)]
pub fn simulate(
    scene: &'static str,
    config: SimulatorConfig,
    body: &Body,
    state: &mut ParticleState,
    world: &mut RigidWorld,
    frames: usize,
    mut drive: impl FnMut(usize, &mut RigidWorld),
    mut watch: impl FnMut(usize, &ParticleState),
) -> Result<(), FidelityError> {
    let mut sim = Simulator::new(config)?;
    for frame in 0..frames {
        drive(frame, world);
        sim.step(body, state, world);
        check_finite(scene, config, frame, state)?;
        watch(frame, state);
    }
    Ok(())
}
