//! PhysTwin's spring-mass model, integrated as its simulator does: explicit
//! spring and dashpot forces, semi-implicit Euler with drag, velocity impulses
//! for self-collision, collider and table contact, 667 sub-steps per frame.
//! This is the fidelity reference; see `shared/reference/physics.md`.

use glam::Vec3;
use rapier3d::math::Pose;

use super::body::{Body, ParticleState};
use super::contact::{APPROACH_EPS, impact_response, margin_response};
use super::integrator::{FrameReport, Integrator, IntegratorKind, contact_forces};
use super::material::{ContactRule, GRAVITY};
use super::parallel::{Disjoint, for_each_range};
use super::rigid_world::FrameMotion;
use super::self_collision::{Candidates, collision_velocity};
use super::simd::SimdLevel;
use super::spring_kernel::{SpringForces, spring_forces};

/// The semi-implicit Euler integrator of PhysTwin.
pub struct PhysTwin {
    substeps: usize,
    /// The SIMD level of its kernels.
    simd: SimdLevel,
    /// The released double position update (see [`IntegratorKind::PhystwinDouble`]).
    double_update: bool,
    forces: SpringForces,
    poses: Vec<Pose>,
    v_before: Vec<Vec3>,
    impulse: Vec<f32>,
}

impl PhysTwin {
    /// An integrator taking `substeps` sub-steps per frame, its kernels at
    /// `simd` (a level the CPU has).
    pub fn new(substeps: usize, simd: SimdLevel) -> Self {
        Self {
            substeps: substeps.max(1),
            simd,
            double_update: false,
            forces: SpringForces::default(),
            poses: Vec::new(),
            v_before: Vec::new(),
            impulse: Vec::new(),
        }
    }
}

impl PhysTwin {
    /// The integrator with Real2Sim-Eval's double position update when colliders are present.
    pub fn with_double_update(substeps: usize, simd: SimdLevel) -> Self {
        Self {
            double_update: true,
            ..Self::new(substeps, simd)
        }
    }
}

/// Contact of one particle with the colliders it is near, on its predicted
/// position, then the table with time of impact; returns the new position.
#[inline]
#[allow(clippy::too_many_arguments)]
fn contacts_and_advance(
    frame: &FrameMotion,
    poses: &[Pose],
    mass: f32,
    mut x: Vec3,
    v: &mut Vec3,
    i: usize,
    impulse_row: &mut [f32],
    ground: (f32, f32, f32),
    dt: f32,
    double_update: bool,
) -> Vec3 {
    // The released double update: the mesh kernel writes x + v dt, with halved collider velocities.
    let collider_speed = if double_update { 0.5 } else { 1.0 };
    for k in frame.near_colliders(i) {
        let collider = frame.collider(k);
        let material = collider.material;
        let Some(c) = frame.contact(k, &poses[k], x + *v * dt) else {
            continue;
        };
        if c.distance >= material.margin {
            continue;
        }
        let surface_velocity = c.velocity * collider_speed;
        let v_rel = *v - surface_velocity;
        let (e, mu) = (material.elasticity, material.friction);
        let new_rel = match material.rule {
            ContactRule::Ours => impact_response(v_rel, c.normal, e, mu),
            ContactRule::Released => margin_response(v_rel, c.normal, e, mu),
        };
        if collider.counts_force(c.normal) {
            impulse_row[k] += mass * (new_rel - v_rel).dot(c.normal);
        }
        *v = surface_velocity + new_rel;
        match material.rule {
            ContactRule::Ours if c.distance < 0.0 => x += c.normal * -c.distance,
            ContactRule::Ours => {}
            // The predicted position goes out to exactly the margin.
            ContactRule::Released => x += c.normal * (material.margin - c.distance),
        }
    }
    if double_update && !frame.is_empty() {
        x += *v * dt;
    }
    let (height, elasticity, friction) = ground;
    let z = x.z - height;
    if z + v.z * dt < 0.0 && v.z < -APPROACH_EPS {
        let after = impact_response(*v, Vec3::Z, elasticity, friction);
        let toi = (-z / v.z).clamp(0.0, dt);
        let moved = x + *v * toi + after * (dt - toi);
        *v = after;
        moved
    } else {
        x + *v * dt
    }
}

/// What advancing a particle through contacts needs, for one sub-step.
struct Step<'a, 'w> {
    frame: &'a FrameMotion<'w>,
    poses: &'a [Pose],
    mass: &'a [f32],
    ground: (f32, f32, f32),
    dt: f32,
    colliders: usize,
    double_update: bool,
}

impl Step<'_, '_> {
    /// Contacts and position update of particle `i` (pinned particles stay).
    ///
    /// # Safety
    /// No other reference to element `i` of `x`, `v` or row `i` of `impulse` may be alive.
    #[inline]
    unsafe fn advance(
        &self,
        body: &Body,
        x: &Disjoint<Vec3>,
        v: &Disjoint<Vec3>,
        impulse: &Disjoint<f32>,
        i: usize,
    ) {
        if body.is_pinned(i) {
            return;
        }
        // SAFETY: the caller guarantees exclusive access to particle i and its row.
        let (xi, vi, row) = unsafe {
            (
                x.get(i),
                v.get(i),
                impulse.slice(i * self.colliders..(i + 1) * self.colliders),
            )
        };
        *xi = contacts_and_advance(
            self.frame,
            self.poses,
            self.mass[i],
            *xi,
            vi,
            i,
            row,
            self.ground,
            self.dt,
            self.double_update,
        );
    }
}

impl Integrator for PhysTwin {
    fn kind(&self) -> IntegratorKind {
        if self.double_update {
            IntegratorKind::PhystwinDouble
        } else {
            IntegratorKind::Phystwin
        }
    }

    fn substeps(&self) -> usize {
        self.substeps
    }

    fn step_frame(
        &mut self,
        body: &Body,
        state: &mut ParticleState,
        frame: &FrameMotion,
    ) -> FrameReport {
        let n = body.len();
        let colliders = frame.len();
        let dt = frame.frame_dt / self.substeps as f32;
        let material = body.material();
        let decay = (-dt * material.drag).exp();
        let gravity = Vec3::from(GRAVITY);
        let ground = (
            frame.ground_height,
            material.ground_elasticity,
            material.ground_friction,
        );
        self.v_before.resize(n, Vec3::ZERO);
        self.impulse.clear();
        self.impulse.resize(n * colliders, 0.0);
        let candidates = material
            .self_collision
            .then(|| Candidates::build(body, &state.x));
        let self_colliding = candidates.as_ref().filter(|c| !c.is_empty());
        let (incidence, inv_mass, mass) = (body.incidence(), body.inv_mass(), body.mass());

        for s in 0..self.substeps {
            frame.body_poses_into((s + 1) as f32 / self.substeps as f32, &mut self.poses);
            spring_forces(self.simd, body, &state.x, &state.v, &mut self.forces);
            let (forces, poses) = (&self.forces, &self.poses);
            let step = Step {
                frame,
                poses,
                mass,
                ground,
                dt,
                colliders,
                double_update: self.double_update,
            };
            {
                let (x, v) = (Disjoint::new(&mut state.x), Disjoint::new(&mut state.v));
                let impulse = Disjoint::new(&mut self.impulse);
                for_each_range(n, |range| {
                    for i in range {
                        let f = forces.on_particle(incidence, i);
                        // SAFETY: each particle index is visited once.
                        let vi = unsafe { v.get(i) };
                        *vi = if body.is_pinned(i) {
                            Vec3::ZERO
                        } else {
                            (*vi + dt * (f * inv_mass[i] + gravity)) * decay
                        };
                        if self_colliding.is_none() {
                            // SAFETY: each particle index is visited once; `vi` is not used again.
                            unsafe { step.advance(body, &x, &v, &impulse, i) };
                        }
                    }
                });
            }
            if let Some(candidates) = self_colliding {
                std::mem::swap(&mut state.v, &mut self.v_before);
                {
                    let (x, v_before) = (&state.x, &self.v_before);
                    let v = Disjoint::new(&mut state.v);
                    for_each_range(n, |range| {
                        for i in range {
                            // SAFETY: each particle index is visited once.
                            unsafe {
                                *v.get(i) = collision_velocity(body, candidates, x, v_before, i)
                            };
                        }
                    });
                }
                let (x, v) = (Disjoint::new(&mut state.x), Disjoint::new(&mut state.v));
                let impulse = Disjoint::new(&mut self.impulse);
                for_each_range(n, |range| {
                    for i in range {
                        // SAFETY: each particle index is visited once.
                        unsafe { step.advance(body, &x, &v, &impulse, i) };
                    }
                });
            }
        }
        FrameReport {
            contact_force: contact_forces(&self.impulse, colliders, frame.frame_dt),
        }
    }
}
