//! The integrator interface: one frame of the deformable body against the
//! rigid world. Each method is one file: [`super::phystwin`], [`super::xpbd`].

use serde::{Deserialize, Serialize};

use super::body::{Body, ParticleState};
use super::rigid_world::FrameMotion;
use crate::names::Named;

/// The integrators, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorKind {
    /// PhysTwin's semi-implicit Euler at dt = 1/30/667 s: the fidelity reference.
    Phystwin,
    /// Extended position-based dynamics with small steps.
    Xpbd,
    /// Projective dynamics with small steps: xpbd's sub-steps, contacts and
    /// friction, the springs solved globally (a factored system) each sub-step.
    Pd,
    /// PhysTwin as Real2Sim-Eval runs it with robot meshes present: the
    /// mesh-contact kernel and the ground kernel each advance the positions,
    /// so they move twice per sub-step, and the colliders' velocities are
    /// halved in the contact response (pipeline.md). For measuring only.
    PhystwinDouble,
}

impl Named for IntegratorKind {
    const ALL: &'static [Self] = &[Self::Phystwin, Self::Xpbd, Self::Pd, Self::PhystwinDouble];

    fn name(self) -> &'static str {
        IntegratorKind::name(self)
    }

    fn help(self) -> &'static str {
        match self {
            IntegratorKind::Phystwin => {
                "PhysTwin's semi-implicit Euler at dt = 1/30/667 s: the fidelity reference"
            }
            IntegratorKind::Xpbd => "Extended position-based dynamics with small steps",
            IntegratorKind::Pd => {
                "Projective dynamics with small steps: xpbd's sub-steps, contacts and friction, the springs solved globally (a factored system) each sub-step"
            }
            IntegratorKind::PhystwinDouble => {
                "PhysTwin as Real2Sim-Eval runs it with robot meshes present: the mesh-contact kernel and the ground kernel each advance the positions, so they move twice per sub-step, and the colliders' velocities are halved in the contact response (pipeline.md). For measuring only"
            }
        }
    }
}

impl IntegratorKind {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            IntegratorKind::Phystwin => "phystwin",
            IntegratorKind::Xpbd => "xpbd",
            IntegratorKind::Pd => "pd",
            IntegratorKind::PhystwinDouble => "phystwin-double",
        }
    }

    /// Sub-steps per frame unless told otherwise.
    pub fn default_substeps(self) -> usize {
        match self {
            IntegratorKind::Phystwin | IntegratorKind::PhystwinDouble => 667,
            IntegratorKind::Xpbd => 32,
            // At 32 a body resting on the table jitters (the contact push and
            // the stiff global solve trade energy); at 64 it is calm.
            IntegratorKind::Pd => 64,
        }
    }
}

impl std::fmt::Display for IntegratorKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What a frame measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameReport {
    /// Per collider (in the order added), the mean normal contact force the
    /// particles exerted on it over the frame (N, particle masses in kg).
    pub contact_force: Vec<f32>,
}

/// One frame of time integration. Implementations own only scratch memory;
/// everything they change is passed in.
pub trait Integrator: Send {
    /// Which integrator this is.
    fn kind(&self) -> IntegratorKind;
    /// Sub-steps per frame.
    fn substeps(&self) -> usize;
    /// Advances `state` by one frame of `frame.frame_dt` seconds.
    fn step_frame(
        &mut self,
        body: &Body,
        state: &mut ParticleState,
        frame: &FrameMotion,
    ) -> FrameReport;
}

/// Per-collider mean forces from per-particle normal impulses (`rows[i * colliders + k]`),
/// summed in particle order.
pub fn contact_forces(rows: &[f32], colliders: usize, frame_dt: f32) -> Vec<f32> {
    let mut sums = vec![0.0f64; colliders];
    for row in rows.chunks_exact(colliders.max(1)) {
        for (s, r) in sums.iter_mut().zip(row) {
            *s += *r as f64;
        }
    }
    sums.into_iter()
        .map(|s| (s / frame_dt as f64) as f32)
        .collect()
}
