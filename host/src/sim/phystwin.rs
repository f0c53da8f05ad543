//! PhysTwin's spring-mass model, integrated as its simulator does: explicit
//! spring and dashpot forces, semi-implicit Euler with drag, velocity impulses
//! for self-collision, collider and table contact, 667 sub-steps per frame.
//! This is the fidelity reference; see `shared/reference/physics.md`.

use glam::Vec3;
use rapier3d::math::Pose;
use wide::f32x4;

use super::body::{Body, ParticleState};
use super::contact::{APPROACH_EPS, impact_response, margin_response};
use super::integrator::{FrameReport, Integrator, IntegratorKind, contact_forces};
use super::material::{ContactRule, GRAVITY};
use super::parallel::{Disjoint, for_each_range};
use super::rigid_world::FrameMotion;
use super::self_collision::{Candidates, collision_velocity};
use super::springs::Incidence;

/// The semi-implicit Euler integrator of PhysTwin.
pub struct PhysTwin {
    substeps: usize,
    /// The released double position update (see [`IntegratorKind::PhystwinDouble`]).
    double_update: bool,
    spring_force: Vec<Vec3>,
    own_force: Vec<Vec3>,
    poses: Vec<Pose>,
    v_before: Vec<Vec3>,
    impulse: Vec<f32>,
}

impl PhysTwin {
    /// An integrator taking `substeps` sub-steps per frame.
    pub fn new(substeps: usize) -> Self {
        Self {
            substeps: substeps.max(1),
            double_update: false,
            spring_force: Vec::new(),
            own_force: Vec::new(),
            poses: Vec::new(),
            v_before: Vec::new(),
            impulse: Vec::new(),
        }
    }
}

impl PhysTwin {
    /// The integrator with Real2Sim-Eval's double position update when colliders are present.
    pub fn with_double_update(substeps: usize) -> Self {
        Self {
            double_update: true,
            ..Self::new(substeps)
        }
    }
}

/// Spring and dashpot forces, particle by particle: for each spring whose
/// first end is `i`, the force on `i` (elastic: strain times Y; dashpot:
/// along the spring) goes to its second-end slot of `by_second_end`, and
/// their sum to `own[i]`.
/// Four springs at a time in SIMD lanes (a short last block repeats its last
/// spring in the spare lanes and ignores them), so every spring is computed
/// by the same lane arithmetic whatever its place.
pub fn spring_forces(
    body: &Body,
    x: &[Vec3],
    v: &[Vec3],
    by_second_end: &mut [Vec3],
    own: &mut [Vec3],
) {
    let springs = body.springs();
    let (b, stiffness, inv_rest) = (&springs.b, body.stiffness(), body.inv_rest_length());
    let incidence = body.incidence();
    let dashpot = f32x4::splat(body.material().dashpot);
    let (one, tiny) = (f32x4::splat(1.0), f32x4::splat(1e-6));
    let (by_second_end, own) = (Disjoint::new(by_second_end), Disjoint::new(own));
    for_each_range(x.len(), |range| {
        for i in range {
            let (xi, vi) = (x[i], v[i]);
            let row = incidence.first_end(i);
            let (b, stiffness, inv_rest) = (
                &b[row.clone()],
                &stiffness[row.clone()],
                &inv_rest[row.clone()],
            );
            let slots = &incidence.second_slot[row];
            let mut sum = [f32x4::ZERO; 3];
            for start in (0..b.len()).step_by(4) {
                let last = b.len() - 1;
                let lanes = [
                    start,
                    (start + 1).min(last),
                    (start + 2).min(last),
                    (start + 3).min(last),
                ];
                let js = lanes.map(|k| b[k] as usize);
                let (xj, vj) = (js.map(|j| x[j]), js.map(|j| v[j]));
                let d = [
                    f32x4::from(xj.map(|p| p.x)) - f32x4::splat(xi.x),
                    f32x4::from(xj.map(|p| p.y)) - f32x4::splat(xi.y),
                    f32x4::from(xj.map(|p| p.z)) - f32x4::splat(xi.z),
                ];
                let dv = [
                    f32x4::from(vj.map(|p| p.x)) - f32x4::splat(vi.x),
                    f32x4::from(vj.map(|p| p.y)) - f32x4::splat(vi.y),
                    f32x4::from(vj.map(|p| p.z)) - f32x4::splat(vi.z),
                ];
                let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                let inv_len = one / len.max(tiny);
                let strain = len * f32x4::from(lanes.map(|k| inv_rest[k])) - one;
                let closing = dv[0] * d[0] + dv[1] * d[1] + dv[2] * d[2];
                let magnitude =
                    f32x4::from(lanes.map(|k| stiffness[k])) * strain + dashpot * closing * inv_len;
                let scale = magnitude * inv_len;
                let f = d.map(|dc| (scale * dc).to_array());
                let valid = (b.len() - start).min(4);
                for k in 0..valid {
                    // SAFETY: every spring has its own slot, and each spring is visited once.
                    unsafe {
                        *by_second_end.get(slots[start + k] as usize) =
                            Vec3::new(f[0][k], f[1][k], f[2][k])
                    };
                }
                let keep = f32x4::from([0, 1, 2, 3].map(|k| if k < valid { 1.0 } else { 0.0 }));
                for c in 0..3 {
                    sum[c] += scale * d[c] * keep;
                }
            }
            let total = sum.map(|s| s.to_array().iter().sum::<f32>());
            // SAFETY: each particle index is visited once.
            unsafe { *own.get(i) = Vec3::from(total) };
        }
    });
}

/// Total spring force on particle `i`: its first-end sum minus the forces of
/// the springs it ends, read in one run of `by_second_end`.
#[inline]
fn gathered_force(incidence: &Incidence, by_second_end: &[Vec3], own: &[Vec3], i: usize) -> Vec3 {
    by_second_end[incidence.second_end(i)]
        .iter()
        .fold(own[i], |f, g| f - *g)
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
        self.spring_force.resize(body.springs().len(), Vec3::ZERO);
        self.own_force.resize(n, Vec3::ZERO);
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
            spring_forces(
                body,
                &state.x,
                &state.v,
                &mut self.spring_force,
                &mut self.own_force,
            );
            let (spring_force, own, poses) = (&self.spring_force, &self.own_force, &self.poses);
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
                        let f = gathered_force(incidence, spring_force, own, i);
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
