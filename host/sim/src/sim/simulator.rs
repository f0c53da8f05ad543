//! The simulator: an integrator, the thread pool it runs on, and one call
//! that advances a body and the rigid world by a frame.

use rayon::ThreadPool;
use thiserror::Error;

use super::body::{Body, ParticleState};
use super::integrator::{FrameReport, Integrator, IntegratorKind};
use super::phystwin::PhysTwin;
use super::rigid_world::RigidWorld;
use super::simd::{SimdError, SimdLevel};
use super::xpbd::Xpbd;

/// Frames per second of the simulation, as the paper's.
pub const FRAME_RATE: f32 = 30.0;

/// Why a simulator could not be made.
#[derive(Debug, Error)]
pub enum SimulatorError {
    /// Zero threads, or zero sub-steps.
    #[error("{name} must be at least 1, got {value}")]
    Zero {
        /// Which setting.
        name: &'static str,
        /// Its value.
        value: usize,
    },
    /// The SIMD level asked for (by the config or `DEFORMGEN_SIMD`) cannot be used.
    #[error(transparent)]
    Simd(#[from] SimdError),
    /// The thread pool could not be started.
    #[error("could not start {threads} simulation threads: {source}")]
    ThreadPool {
        /// Threads asked for.
        threads: usize,
        /// What rayon said.
        source: rayon::ThreadPoolBuildError,
    },
}

/// How to simulate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulatorConfig {
    /// Which integrator.
    pub integrator: IntegratorKind,
    /// Sub-steps per frame; the integrator's default when `None`.
    pub substeps: Option<usize>,
    /// Worker threads.
    pub threads: usize,
    /// The kernels' SIMD level; when `None`, the one `DEFORMGEN_SIMD`
    /// names, else the widest the CPU has.
    pub simd: Option<SimdLevel>,
}

impl SimulatorConfig {
    /// The given integrator with its default sub-steps, on `threads` threads.
    pub fn new(integrator: IntegratorKind, threads: usize) -> Self {
        Self {
            integrator,
            substeps: None,
            threads,
            simd: None,
        }
    }
}

/// Advances bodies frame by frame. Owns only its integrator's scratch memory
/// and its threads; the body, its state and the world are passed to `step`.
pub struct Simulator {
    integrator: Box<dyn Integrator>,
    pool: ThreadPool,
    simd: SimdLevel,
}

impl Simulator {
    /// A simulator as configured.
    pub fn new(config: SimulatorConfig) -> Result<Self, SimulatorError> {
        if config.threads == 0 {
            return Err(SimulatorError::Zero {
                name: "threads",
                value: 0,
            });
        }
        let substeps = config
            .substeps
            .unwrap_or(config.integrator.default_substeps());
        if substeps == 0 {
            return Err(SimulatorError::Zero {
                name: "substeps",
                value: 0,
            });
        }
        let simd = match config.simd {
            Some(level) => level.checked()?,
            None => SimdLevel::from_env()?,
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads)
            .thread_name(|i| format!("deformgen-sim-{i}"))
            .build()
            .map_err(|source| SimulatorError::ThreadPool {
                threads: config.threads,
                source,
            })?;
        let integrator: Box<dyn Integrator> = match config.integrator {
            IntegratorKind::Phystwin => Box::new(PhysTwin::new(substeps, simd)),
            IntegratorKind::PhystwinDouble => {
                Box::new(PhysTwin::with_double_update(substeps, simd))
            }
            IntegratorKind::Xpbd => Box::new(Xpbd::new(substeps, simd)),
            IntegratorKind::Pd => Box::new(Xpbd::projective(substeps, simd)),
        };
        Ok(Self {
            integrator,
            pool,
            simd,
        })
    }

    /// `count` simulators as configured, one per parallel worker, every one
    /// made before a worker starts, so one that cannot be made stops a run
    /// before any job is computed.
    pub fn for_workers(config: SimulatorConfig, count: usize) -> Result<Vec<Self>, SimulatorError> {
        (0..count).map(|_| Self::new(config)).collect()
    }

    /// Which integrator runs.
    pub fn kind(&self) -> IntegratorKind {
        self.integrator.kind()
    }

    /// Sub-steps per frame.
    pub fn substeps(&self) -> usize {
        self.integrator.substeps()
    }

    /// The SIMD level its kernels run at.
    pub fn simd(&self) -> SimdLevel {
        self.simd
    }

    /// Worker threads.
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Advances `state` and the kinematic colliders of `world` by one frame.
    pub fn step(
        &mut self,
        body: &Body,
        state: &mut ParticleState,
        world: &mut RigidWorld,
    ) -> FrameReport {
        let integrator = &mut self.integrator;
        let report = self.pool.install(|| {
            let frame = world.frame_motion(state, 1.0 / FRAME_RATE);
            integrator.step_frame(body, state, &frame)
        });
        world.finish_frame();
        report
    }
}
