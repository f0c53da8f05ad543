//! Making one new object state with a perturbation plugin (pipeline.md,
//! stage 1). The host owns the physics: a plugin either edits the source
//! state, which the host then settles, or returns a plan of gripper
//! motions, which the host executes from the demonstration's grasp.

use glam::Vec3;
use nalgebra::{UnitQuaternion, Vector3};
use std::path::Path;
use thiserror::Error;

use crate::analysis::plausibility::Plausibility;
use crate::episode::demo::{Demo, grasp_frame};
use crate::episode::scene::{Scene, SceneError};
use crate::plugin::{CallError, PerturbAnswer, Plugin};
use crate::robot::controller::{CommandError, parse_command, start_pose, to_command};
use crate::sim::body::{BodyError, ParticleState};
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::{Simulator, SimulatorConfig};
use crate::task::spec::Task;
use deformgen_ipc_schemas::plugin::abi::PlanStep;
use deformgen_ipc_schemas::plugin::author::PerturbInput;

/// Why [`Source::load`] could not give a run's source.
#[derive(Debug, Error)]
pub enum SourceLoadError {
    /// The demonstration file could not be read, or is not of the task.
    #[error(transparent)]
    Demo(#[from] crate::episode::demo::DemoError),
    /// The simulator settings are invalid.
    #[error(transparent)]
    Simulator(#[from] crate::sim::simulator::SimulatorError),
    /// Replaying the demonstration to the grasp failed.
    #[error(transparent)]
    Prepare(#[from] PrepareError),
}

/// Why the source of a perturbation run could not be prepared.
#[derive(Debug, Error)]
pub enum PrepareError {
    /// The demonstration never closes the gripper.
    #[error(
        "the demonstration never closes the gripper (no frames where its command rises by more than 0.01), so there is no grasp to perturb from"
    )]
    NoGrasp,
    /// The augmentation's start frame is past the grasp.
    #[error(
        "augmentation.start_frame {start} is after the demonstration's grasp frame {grasp}; it must not be"
    )]
    StartAfterGrasp {
        /// The start frame.
        start: usize,
        /// The grasp frame.
        grasp: usize,
    },
    /// The scene could not be built.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The demonstration could not be replayed to its grasp.
    #[error("replaying the demonstration to its grasp, frame {frame}: {source}")]
    Replay {
        /// The frame.
        frame: usize,
        /// Why.
        source: CommandError,
    },
}

/// Why one state could not be made. The run goes on with the next.
#[derive(Debug, Error)]
pub enum JobError {
    /// The plugin failed or panicked.
    #[error(transparent)]
    Plugin(#[from] CallError),
    /// The plugin's state has a non-finite position.
    #[error("the plugin's state has a non-finite position at particle {particle}")]
    NonFinite {
        /// The particle (object order).
        particle: usize,
    },
    /// A plan step could not be executed.
    #[error("plan step {step}: {source}")]
    Step {
        /// The step (from 0).
        step: usize,
        /// Why.
        source: CommandError,
    },
    /// The plugin's state does not fit the object.
    #[error("the plugin's state does not fit the object: {0}")]
    BadState(#[from] BodyError),
    /// The simulation diverged.
    #[error("the simulation diverged at frame {frame} of settling or executing the plan")]
    Diverged {
        /// The frame.
        frame: usize,
    },
}

/// Everything every state of a run starts from.
#[derive(Clone)]
pub struct Source {
    /// The task.
    pub task: Task,
    /// The source state, the demonstration's first frame, in the object's own order.
    pub initial: Vec<[f32; 3]>,
    /// The object's rest positions, in its own order.
    pub rest: Vec<[f32; 3]>,
    /// The scene at the demonstration's grasp, after the settling of pipeline.md.
    pub at_grasp: Scene,
    /// The command of the grasp frame.
    pub grasp_command: [f32; 8],
    /// The grasp frame.
    pub grasp_frame: usize,
}

/// One state made.
#[derive(Clone, Debug)]
pub struct Made {
    /// Positions in the object's own order.
    pub positions: Vec<[f32; 3]>,
    /// Its measures.
    pub plausibility: Plausibility,
    /// `edited` or `plan`.
    pub answer: &'static str,
    /// Plan steps dropped because their target was out of the arm's reach.
    pub dropped_steps: usize,
    /// Frames simulated for it.
    pub frames: usize,
}

impl Source {
    /// The source of `task` (with `set` merged into plugin `plugin`'s
    /// strategy table) and its demonstration in `demo_file`, prepared with
    /// `integrator` (the task's when `None`); with the one-thread simulator
    /// configuration every state is made with.
    pub fn load(
        task: Task,
        demo_file: &Path,
        integrator: Option<IntegratorKind>,
        plugin: &str,
        set: toml::Table,
    ) -> Result<(Self, SimulatorConfig), SourceLoadError> {
        let demo = Demo::from_file(demo_file)?;
        Self::from_demo(task, &demo, demo_file, integrator, plugin, set)
    }

    /// As [`Source::load`], from a demonstration already read from `demo_file`
    /// (so that a caller that has loaded the task and its demonstration
    /// hands down the copies it holds).
    pub fn from_demo(
        mut task: Task,
        demo: &Demo,
        demo_file: &Path,
        integrator: Option<IntegratorKind>,
        plugin: &str,
        set: toml::Table,
    ) -> Result<(Self, SimulatorConfig), SourceLoadError> {
        task.spec
            .strategies
            .entry(plugin.to_string())
            .or_default()
            .extend(set);
        let initial = demo.initial_state_for(demo_file, &task.spec.name, &task.body)?;
        let simulator = SimulatorConfig::new(integrator.unwrap_or(task.spec.integrator), 1);
        let mut prepare = Simulator::new(simulator)?;
        let source = Self::prepare(&task, demo, initial, &mut prepare)?;
        Ok((source, simulator))
    }

    /// Replays `demo` from its first frame to `augmentation.start_frame`, settles
    /// `settle_before` frames holding that command, and replays on to the grasp.
    pub fn prepare(
        task: &Task,
        demo: &Demo,
        initial: ParticleState,
        simulator: &mut Simulator,
    ) -> Result<Self, PrepareError> {
        let grasp = grasp_frame(&demo.commands).ok_or(PrepareError::NoGrasp)?;
        let a = &task.spec.augmentation;
        if a.start_frame > grasp {
            return Err(PrepareError::StartAfterGrasp {
                start: a.start_frame,
                grasp,
            });
        }
        let mut scene = Scene::new(task, initial.clone())?;
        let mut run = |scene: &mut Scene, frame: usize| {
            scene
                .step(simulator, &demo.commands[frame])
                .map(|_| ())
                .map_err(|source| PrepareError::Replay { frame, source })
        };
        for frame in 0..a.start_frame {
            run(&mut scene, frame)?;
        }
        for _ in 0..a.settle_before {
            run(&mut scene, a.start_frame)?;
        }
        for frame in a.start_frame..=grasp {
            run(&mut scene, frame)?;
        }
        Ok(Self {
            task: task.clone(),
            initial: task.body.arrays_in_original_order(&initial),
            rest: task.body.arrays_in_original_order(&task.body.rest_state()),
            at_grasp: scene,
            grasp_command: demo.commands[grasp],
            grasp_frame: grasp,
        })
    }

    /// Makes state `index` with `plugin` and its parameters `params` (JSON).
    pub fn make(
        &self,
        plugin: &Plugin,
        params: &str,
        index: u64,
        seed: u64,
        simulator: &mut Simulator,
    ) -> Result<Made, JobError> {
        let body = &self.task.body;
        let tool = self.at_grasp.robot.tool_pose().translation.vector;
        let call = PerturbInput {
            positions: &self.initial,
            rest: &self.rest,
            params,
            seed,
            index,
            grasp: [tool.x as f32, tool.y as f32, tool.z as f32],
            table_height: self.at_grasp.world.ground_height(),
        };
        let mut out = self.initial.clone();
        let answer = plugin.perturb(&call, &mut out)?;
        let (scene, frames, kind, dropped_steps) = match answer {
            PerturbAnswer::Edited => {
                let (scene, frames) = self.settle(&out, simulator)?;
                (scene, frames, "edited", 0)
            }
            PerturbAnswer::Plan(plan) => {
                let (scene, dropped) = self.execute(&plan, simulator)?;
                (scene, plan.len(), "plan", dropped)
            }
        };
        let plausibility = Plausibility::measure(
            body,
            &scene.state,
            scene.world.ground_height(),
            &self.task.spec.fixtures,
        );
        Ok(Made {
            positions: body.arrays_in_original_order(&scene.state),
            plausibility,
            answer: kind,
            dropped_steps,
            frames,
        })
    }

    /// Executes `plan` from the grasp. A step whose target the arm cannot
    /// reach is dropped (the arm holds its last target for that frame, as at
    /// a workspace limit); returns the scene and how many were dropped.
    fn execute(
        &self,
        plan: &[PlanStep],
        simulator: &mut Simulator,
    ) -> Result<(Scene, usize), JobError> {
        let mut scene = self.at_grasp.clone();
        let (mut pose, _) =
            parse_command(&self.grasp_command).expect("demo commands are checked on load");
        let mut dropped = 0;
        for (step, s) in plan.iter().enumerate() {
            let [x, y, z] = s.translation.map(f64::from);
            let mut next = pose;
            next.translation.vector += Vector3::new(x, y, z);
            next.rotation *= UnitQuaternion::from_axis_angle(&Vector3::z_axis(), s.yaw as f64);
            let gripper = s.gripper.clamp(0.0, 1.0);
            match scene.step(simulator, &to_command(&next, gripper)) {
                Ok(_) => pose = next,
                Err(CommandError::Unreachable(_)) => {
                    dropped += 1;
                    scene
                        .step(simulator, &to_command(&pose, gripper))
                        .map_err(|source| JobError::Step { step, source })?;
                }
                Err(source) => return Err(JobError::Step { step, source }),
            }
            if !scene.state.is_finite() {
                return Err(JobError::Diverged { frame: step });
            }
        }
        Ok((scene, dropped))
    }

    /// Settles an edited state (object order) with the robot parked at its
    /// start pose, for the augmentation's settle and hold frames.
    fn settle(
        &self,
        edited: &[[f32; 3]],
        simulator: &mut Simulator,
    ) -> Result<(Scene, usize), JobError> {
        if let Some(particle) = edited.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(JobError::NonFinite { particle });
        }
        let positions: Vec<Vec3> = edited.iter().map(|p| Vec3::from(*p)).collect();
        let state = self.task.body.state_from_original_order(&positions)?;
        let mut scene = Scene::new(&self.task, state).expect("the source scene was built");
        let park = to_command(&start_pose(), 0.0);
        let a = &self.task.spec.augmentation;
        let frames = a.settle_after + a.hold_frames;
        for frame in 0..frames {
            scene
                .step(simulator, &park)
                .expect("the start pose is reachable");
            if !scene.state.is_finite() {
                return Err(JobError::Diverged { frame });
            }
        }
        Ok((scene, frames))
    }
}
