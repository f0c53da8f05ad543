//! Replaying commands in a task's scene: the particle positions and the
//! executed 8-D state of every frame, and the task's verdict on them.

use glam::Vec3;
use thiserror::Error;

use super::scene::{Scene, SceneError};
use crate::robot::controller::CommandError;
use crate::sim::body::ParticleState;
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};
use crate::task::outcome::Outcome;
use crate::task::spec::Task;

/// Why a replay stopped.
#[derive(Debug, Error)]
pub enum ReplayError {
    /// The scene could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
    /// A command was refused (the robot did not move on it).
    #[error("command of frame {frame}: {source}")]
    Command {
        /// The frame (from 0).
        frame: usize,
        /// Why.
        source: CommandError,
    },
    /// The simulation produced a non-finite position.
    #[error(
        "the simulation diverged at frame {frame}: a particle position is not finite; try more sub-steps or the other integrator"
    )]
    Diverged {
        /// The frame (from 0).
        frame: usize,
    },
}

/// A replayed episode.
#[derive(Clone, Debug)]
pub struct Episode {
    /// Particle positions after each frame, in the body's storage order.
    pub history: Vec<Vec<Vec3>>,
    /// The executed robot state after each frame (8-D).
    pub executed: Vec<[f32; 8]>,
    /// The task's verdict.
    pub outcome: Outcome,
}

/// Replays `commands` in the scene of `task`, the object starting at `state`.
pub fn replay(
    task: &Task,
    state: ParticleState,
    commands: &[[f32; 8]],
    config: SimulatorConfig,
) -> Result<Episode, ReplayError> {
    replay_watched(task, state, commands, config, |_, _| {})
}

/// [`replay`], calling `on_frame(frame, scene)` after every frame is stepped.
pub fn replay_watched(
    task: &Task,
    state: ParticleState,
    commands: &[[f32; 8]],
    config: SimulatorConfig,
    on_frame: impl FnMut(usize, &Scene),
) -> Result<Episode, ReplayError> {
    let mut simulator = Simulator::new(config)?;
    let scene = Scene::new(task, state)?;
    replay_scene(task, scene, &mut simulator, commands, on_frame)
}

/// [`replay_watched`] from a scene already built (and settled, or its arm
/// set up) on a simulator of the caller's.
pub fn replay_scene(
    task: &Task,
    mut scene: Scene,
    simulator: &mut Simulator,
    commands: &[[f32; 8]],
    mut on_frame: impl FnMut(usize, &Scene),
) -> Result<Episode, ReplayError> {
    let mut history = Vec::with_capacity(commands.len());
    let mut executed = Vec::with_capacity(commands.len());
    for (frame, command) in commands.iter().enumerate() {
        scene
            .step(simulator, command)
            .map_err(|source| ReplayError::Command { frame, source })?;
        if !scene.state.is_finite() {
            return Err(ReplayError::Diverged { frame });
        }
        history.push(scene.state.x.clone());
        executed.push(scene.robot.state());
        on_frame(frame, &scene);
    }
    let outcome = task.success.evaluate(&scene.body, &history);
    Ok(Episode {
        history,
        executed,
        outcome,
    })
}
