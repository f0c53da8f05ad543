//! The commands an experiment's stages run, typed: a `generate`, a
//! `train` and an `eval`, each with the settings the experiment gives it
//! and a `to_args()` that spells them as the command line. The flags are
//! named once, in [`flag`], and the CLI declares those options from the
//! same constants, so a flag renamed on one side only does not build.

use std::path::PathBuf;

use super::method::MethodSpec;
use crate::eval::Protocol;
use crate::eval::images::ObservationImages;
use crate::names::Named;
use crate::pipeline::reference_check::CheckSpec;
use crate::render::Cameras;
use crate::train::PolicyKind;
use crate::train::images::ImageSize;

/// The long names (without `--`) of the options an experiment sets; the
/// CLI's `generate`, `train` and `eval` declare them from these.
pub mod flag {
    /// The task (`generate`, `eval`).
    pub const TASK: &str = "task";
    /// The method (`generate`).
    pub const METHOD: &str = "method";
    /// The synthesis preset (`generate`).
    pub const PRESET: &str = "preset";
    /// States to perturb (`generate`); the suite's folder (`eval`).
    pub const STATES: &str = "states";
    /// The cap on states made (`generate`).
    pub const MAX_STATES: &str = "max-states";
    /// Successes for the training split (`generate`).
    pub const TRAIN: &str = "train";
    /// Successes for the test split (`generate`).
    pub const TEST: &str = "test";
    /// Parallel jobs (`generate`, `eval`).
    pub const WORKERS: &str = "workers";
    /// Hide the progress bars (`generate`, `train`).
    pub const QUIET: &str = "quiet";
    /// The output folder (all three).
    pub const OUT: &str = "out";
    /// Which cameras render (`generate`, `eval`).
    pub const CAMERAS: &str = "cameras";
    /// The cameras' image size (`generate`, `eval`).
    pub const SIZE: &str = "size";
    /// How the images are drawn (`generate`, `eval`, `render`).
    pub const RENDERER: &str = "renderer";
    /// The seed of state 0 (`generate`) or of training (`train`).
    pub const SEED: &str = "seed";
    /// The run whose states are copied (`generate`).
    pub const STATES_FROM: &str = "states-from";
    /// The reference check (`generate`).
    pub const CHECK: &str = "check";
    /// A training dataset (`train`).
    pub const DATASET: &str = "dataset";
    /// The policy kind (`train`) or address (`eval`).
    pub const POLICY: &str = "policy";
    /// Optimiser steps (`train`).
    pub const STEPS: &str = "steps";
    /// Samples per step (`train`).
    pub const BATCH: &str = "batch";
    /// Training threads (`train`).
    pub const THREADS: &str = "threads";
    /// Train on the first K episodes (`train`).
    pub const EPISODES: &str = "episodes";
    /// The evaluation protocol (`eval`).
    pub const PROTOCOL: &str = "protocol";
    /// Actions executed per answer (`eval`).
    pub const REPLAN: &str = "replan";
    /// The images shown to the policy (`eval`).
    pub const IMAGES: &str = "images";
}

/// A command line being built, flag by flag.
struct Line(Vec<String>);

impl Line {
    fn new(command: &str) -> Self {
        Self(vec![command.into()])
    }

    fn value(&mut self, name: &str, value: impl ToString) -> &mut Self {
        self.0.push(format!("--{name}"));
        self.0.push(value.to_string());
        self
    }

    fn path(&mut self, name: &str, path: &std::path::Path) -> &mut Self {
        self.value(name, path.to_string_lossy())
    }

    fn switch(&mut self, name: &str) -> &mut Self {
        self.0.push(format!("--{name}"));
        self
    }

    fn maybe(&mut self, name: &str, value: Option<impl ToString>) -> &mut Self {
        if let Some(value) = value {
            self.value(name, value);
        }
        self
    }
}

/// What the cameras of a run render: `--cameras` when not both, and
/// `--size` when given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageCameras {
    /// Which cameras render.
    pub cameras: Cameras,
    /// Their image size (the cameras' own when none).
    pub size: Option<(usize, usize)>,
}

impl StageCameras {
    /// The cameras the runs of `policy`'s experiment need: none for the
    /// keypoints policy, both at the image policy's size for it.
    pub fn of(policy: PolicyKind) -> Self {
        match policy {
            PolicyKind::Keypoints => Self {
                cameras: Cameras::None,
                size: None,
            },
            PolicyKind::Image => Self {
                cameras: Cameras::Both,
                size: Some((ImageSize::DEFAULT.width, ImageSize::DEFAULT.height)),
            },
        }
    }

    fn add_to(self, line: &mut Line) {
        if self.cameras != Cameras::Both {
            line.value(flag::CAMERAS, self.cameras.name());
        }
        if let Some((width, height)) = self.size {
            line.value(flag::SIZE, format!("{width}x{height}"));
        }
    }
}

/// A data run: `deformgen generate`.
#[derive(Clone, Debug, PartialEq)]
pub struct GenerateCommand {
    /// The task's name.
    pub task: String,
    /// The method and its preset.
    pub method: MethodSpec,
    /// States to perturb.
    pub states: u64,
    /// Successes for the training split.
    pub train: usize,
    /// Successes for the test split.
    pub test: usize,
    /// Parallel jobs.
    pub workers: usize,
    /// The run folder.
    pub out: PathBuf,
    /// What the cameras render.
    pub cameras: StageCameras,
    /// The seed of state 0 (the task's when none).
    pub seed: Option<u64>,
    /// At most this many states in all, when a short yield is topped up.
    pub max_states: Option<u64>,
    /// The run whose states are copied.
    pub states_from: Option<PathBuf>,
    /// The reference check asked of the run.
    pub check: Option<CheckSpec>,
}

impl GenerateCommand {
    /// The command's arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut line = Line::new("generate");
        line.value(flag::TASK, &self.task)
            .value(flag::METHOD, self.method.method_name())
            .value(flag::PRESET, self.method.preset.name())
            .value(flag::STATES, self.states)
            .value(flag::TRAIN, self.train)
            .value(flag::TEST, self.test)
            .value(flag::WORKERS, self.workers)
            .switch(flag::QUIET)
            .path(flag::OUT, &self.out);
        self.cameras.add_to(&mut line);
        line.maybe(flag::SEED, self.seed)
            .maybe(flag::MAX_STATES, self.max_states)
            .maybe(
                flag::STATES_FROM,
                self.states_from.as_ref().map(|p| p.to_string_lossy()),
            )
            .maybe(flag::CHECK, self.check);
        line.0
    }
}

/// A training run: `deformgen train`.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainCommand {
    /// The training split's LeRobot v3.0 dataset.
    pub dataset: PathBuf,
    /// The policy kind.
    pub policy: PolicyKind,
    /// Optimiser steps.
    pub steps: usize,
    /// Samples per step.
    pub batch: usize,
    /// The training seed.
    pub seed: u64,
    /// Threads.
    pub threads: usize,
    /// The checkpoint folder.
    pub out: PathBuf,
    /// Only the first this many episodes.
    pub episodes: Option<usize>,
}

impl TrainCommand {
    /// The command's arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut line = Line::new("train");
        line.path(flag::DATASET, &self.dataset)
            .value(flag::POLICY, self.policy.name())
            .value(flag::STEPS, self.steps)
            .value(flag::BATCH, self.batch)
            .value(flag::SEED, self.seed)
            .value(flag::THREADS, self.threads)
            .switch(flag::QUIET)
            .path(flag::OUT, &self.out)
            .maybe(flag::EPISODES, self.episodes);
        line.0
    }
}

/// An evaluation: `deformgen eval` of one policy on one suite.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalCommand {
    /// The task's name.
    pub task: String,
    /// The suite's perturbation folder.
    pub states: PathBuf,
    /// The policy's address.
    pub policy: String,
    /// The protocol.
    pub protocol: Protocol,
    /// Actions executed from each answer.
    pub replan: usize,
    /// Parallel episodes.
    pub workers: usize,
    /// The evaluation folder.
    pub out: PathBuf,
    /// What the cameras render.
    pub cameras: StageCameras,
    /// The images the policy is shown.
    pub images: ObservationImages,
}

impl EvalCommand {
    /// The command's arguments.
    pub fn to_args(&self) -> Vec<String> {
        let mut line = Line::new("eval");
        line.value(flag::TASK, &self.task)
            .path(flag::STATES, &self.states)
            .value(flag::POLICY, &self.policy)
            .value(flag::PROTOCOL, self.protocol.name())
            .value(flag::REPLAN, self.replan)
            .value(flag::WORKERS, self.workers)
            .path(flag::OUT, &self.out);
        self.cameras.add_to(&mut line);
        if !self.images.is_rendered() {
            line.value(flag::IMAGES, self.images.name());
        }
        line.0
    }
}
