//! Extended position-based dynamics with small steps (Macklin et al. 2016,
//! 2019): the same springs, dashpots, drag, contacts and friction as
//! [`super::phystwin`], in a few dozen sub-steps of one constraint pass each.
//!
//! A spring of stiffness Y (force per unit strain) and rest length L0 is a
//! distance constraint of compliance L0 / Y; its dashpot c is XPBD damping
//! with the same coefficient. Contacts are position projections with Coulomb
//! friction on the sub-step's tangential displacement (the friction rule of
//! [`super::contact`], applied to displacements) and restitution in a velocity
//! pass; self-collision separates close pairs, then applies PhysTwin's impulse.
//! A particle far from a fixture is not queried against it again until it has
//! moved as far as it stood from the fixture's margin ([`super::clearance`]):
//! the same contacts.
//! The same loop with [`super::projective`]'s global solve in place of the
//! projections is the integrator `pd`.

use glam::Vec3;
use rapier3d::math::Pose;
use wide::f32x4;

use super::body::{Body, ParticleState};
use super::clearance::Clearance;
use super::contact::friction_scale;
use super::integrator::{FrameReport, Integrator, IntegratorKind, contact_forces};
use super::material::{ContactRule, GRAVITY, Material};
use super::parallel::{Disjoint, for_each_group, for_each_range};
use super::projective::ProjectiveSolve;
use super::rigid_world::FrameMotion;
use super::self_collision::{Candidates, collision_velocity, separated_position};
use super::springs::PackedSpring;

/// A surface a particle touches, at its contact point.
struct Surface {
    normal: Vec3,
    velocity: Vec3,
    elasticity: f32,
    friction: f32,
}

/// Pushes `x` out of a surface by `depth` along its normal and removes
/// tangential motion (relative to the surface, over the sub-step) by Coulomb
/// friction.
#[inline]
fn touch(x: &mut Vec3, surface: &Surface, depth: f32, x_prev: Vec3, h: f32) {
    let n = surface.normal;
    *x += n * depth;
    let moved = *x - x_prev - surface.velocity * h;
    let tangential = moved - moved.dot(n) * n;
    *x -= (1.0 - friction_scale(surface.friction, depth, tangential.length())) * tangential;
}

/// What resolving a particle's contacts needs, for one sub-step.
struct Contact<'a, 'w> {
    frame: &'a FrameMotion<'w>,
    poses: &'a [Pose],
    material: &'a Material,
    mass: &'a [f32],
    h: f32,
    /// Slower impacts than this do not bounce (no jitter at rest).
    bounce_threshold: f32,
}

impl Contact<'_, '_> {
    /// Projects particle `i` out of the colliders and the table with
    /// friction, adds the pushes to its impulse `row`, and returns its new
    /// velocity: the sub-step's displacement over `h`, with the last surface
    /// touched bouncing it back by its restitution (an approaching particle,
    /// or under the released rule any particle within the margin).
    #[inline]
    fn resolve(
        &self,
        i: usize,
        x: &mut Vec3,
        (x_prev, v_prev): (Vec3, Vec3),
        row: &mut [f32],
        clearance: &mut [Clearance],
    ) -> Vec3 {
        let mut last: Option<(Surface, ContactRule)> = None;
        for k in self.frame.near_colliders(i) {
            let collider = self.frame.collider(k);
            let m = collider.material;
            if collider.distance_bounds_contact
                && clearance[k].holds(self.frame, k, &self.poses[k], *x)
            {
                continue;
            }
            if let Some(c) = self.frame.contact(k, &self.poses[k], *x)
                && c.distance < m.margin
            {
                let surface = Surface {
                    normal: c.normal,
                    velocity: c.velocity,
                    elasticity: m.elasticity,
                    friction: m.friction,
                };
                let depth = m.margin - c.distance;
                touch(x, &surface, depth, x_prev, self.h);
                if collider.counts_force(c.normal) {
                    row[k] += self.mass[i] * depth / self.h;
                }
                last = Some((surface, m.rule));
            }
        }
        let below = self.frame.ground_height - x.z;
        if below > 0.0 {
            let surface = Surface {
                normal: Vec3::Z,
                velocity: Vec3::ZERO,
                elasticity: self.material.ground_elasticity,
                friction: self.material.ground_friction,
            };
            touch(x, &surface, below, x_prev, self.h);
            last = Some((surface, ContactRule::Ours));
        }
        let mut v = (*x - x_prev) / self.h;
        if let Some((b, rule)) = last {
            let approach = (v_prev - b.velocity).dot(b.normal);
            let bounces = match rule {
                ContactRule::Ours => b.elasticity > 0.0 && approach < -self.bounce_threshold,
                ContactRule::Released => true,
            };
            if bounces {
                let normal_speed = (v - b.velocity).dot(b.normal);
                v += b.normal * (-b.elasticity * approach - normal_speed);
            }
        }
        v
    }
}

/// The small-step XPBD integrator.
pub struct Xpbd {
    substeps: usize,
    x_prev: Vec<Vec3>,
    v_prev: Vec<Vec3>,
    snapshot: Vec<Vec3>,
    impulse: Vec<f32>,
    /// Per particle and collider, how far it stood from the collider.
    clearance: Vec<Clearance>,
    coefficients: Vec<f32x4>,
    rows: Rows,
    poses: Vec<Pose>,
    /// The global spring solve that replaces the projections, for `pd`.
    projective: Option<ProjectiveSolve>,
}

impl Xpbd {
    /// An integrator taking `substeps` sub-steps per frame.
    pub fn new(substeps: usize) -> Self {
        Self {
            projective: None,
            substeps: substeps.max(1),
            x_prev: Vec::new(),
            v_prev: Vec::new(),
            snapshot: Vec::new(),
            impulse: Vec::new(),
            clearance: Vec::new(),
            coefficients: Vec::new(),
            rows: Rows::default(),
            poses: Vec::new(),
        }
    }
}

/// Per packed spring, for sub-steps of `h` seconds: its rest length, its
/// damping factor gamma and, for each end, its inverse mass over the XPBD
/// denominator (zero for springs that do nothing), so a projection reads no
/// masses.
fn spring_coefficients(body: &Body, h: f32, out: &mut Vec<f32x4>) {
    let w = body.inv_mass();
    let dashpot = body.material().dashpot;
    out.clear();
    out.extend(body.colouring().springs.iter().map(|s| {
        let (wi, wj) = (w[s.a as usize], w[s.b as usize]);
        if !s.compliance.is_finite() || wi + wj == 0.0 {
            return f32x4::new([s.rest_length, 0.0, 0.0, 0.0]);
        }
        let gamma = s.compliance * dashpot / h;
        let inv_denominator = 1.0 / ((1.0 + gamma) * (wi + wj) + s.compliance / (h * h));
        f32x4::new([
            s.rest_length,
            gamma,
            wi * inv_denominator,
            wj * inv_denominator,
        ])
    }));
}

/// Springs projected together, one per SIMD lane.
const LANES: usize = 4;

/// Up to [`LANES`] points, one per lane, as three coordinate vectors.
#[derive(Clone, Copy)]
struct Points {
    x: f32x4,
    y: f32x4,
    z: f32x4,
}

impl Points {
    /// The points of `rows` (x, y, z, unused), one per lane.
    #[inline(always)]
    fn from_rows(rows: [f32x4; LANES]) -> Self {
        let [x, y, z, _] = f32x4::transpose(rows);
        Self { x, y, z }
    }

    /// Each lane's point as a row (x, y, z, 0).
    #[inline(always)]
    fn to_rows(self) -> [f32x4; LANES] {
        f32x4::transpose([self.x, self.y, self.z, f32x4::ZERO])
    }

    /// Lane-wise dot products, summed in [`Vec3::dot`]'s order.
    #[inline(always)]
    fn dot(self, other: Self) -> f32x4 {
        self.x * other.x + self.y * other.y + self.z * other.z
    }

    /// Lane-wise `self - other`.
    #[inline(always)]
    fn minus(self, other: Self) -> Self {
        Self {
            x: self.x - other.x,
            y: self.y - other.y,
            z: self.z - other.z,
        }
    }

    /// Lane-wise `self + other`.
    #[inline(always)]
    fn plus(self, other: Self) -> Self {
        Self {
            x: self.x + other.x,
            y: self.y + other.y,
            z: self.z + other.z,
        }
    }

    /// Each lane's point times its lane of `s`.
    #[inline(always)]
    fn scaled(self, s: f32x4) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    /// Each lane's point over its lane of `s`.
    #[inline(always)]
    fn over(self, s: f32x4) -> Self {
        Self {
            x: self.x / s,
            y: self.y / s,
            z: self.z / s,
        }
    }
}

/// One XPBD projection of each of `springs` (at most [`LANES`], sharing no
/// particle) with its `coefficients`, on positions `x` and the sub-step's
/// start `x_prev` (rows x, y, z, 0), one spring per lane. Every lane sees
/// the same IEEE operations in the same order as the scalar [`Vec3`]
/// projection, so the result is the same bit for bit.
///
/// # Safety
/// No other reference to the springs' particles may be alive.
#[inline(always)]
unsafe fn project_lanes(
    x: &Disjoint<f32x4>,
    springs: &[PackedSpring],
    coefficients: &[f32x4],
    x_prev: &[f32x4],
) {
    // Rows of both ends now and at the sub-step's start, and of the
    // coefficients; absent lanes zero.
    let mut ends = [[f32x4::ZERO; LANES]; 4];
    let mut coefficient_rows = [f32x4::ZERO; LANES];
    for (k, (spring, c)) in springs.iter().zip(coefficients).enumerate() {
        let (i, j) = (spring.a as usize, spring.b as usize);
        // SAFETY: the caller holds no other reference to the springs' particles.
        (ends[0][k], ends[1][k]) = unsafe { (*x.get(i), *x.get(j)) };
        (ends[2][k], ends[3][k], coefficient_rows[k]) = (x_prev[i], x_prev[j], *c);
    }
    let [xi, xj, pi, pj] = ends.map(Points::from_rows);
    let [rest, gamma, step_i, step_j] = f32x4::transpose(coefficient_rows);

    let d = xj.minus(xi);
    let len = d.dot(d).sqrt();
    let n = d.over(len);
    let relative_motion = n.dot(xj.minus(pj).minus(xi.minus(pi)));
    let dl = rest - len - gamma * relative_motion;
    let moved_i = xi.minus(n.scaled(step_i * dl)).to_rows();
    let moved_j = xj.plus(n.scaled(step_j * dl)).to_rows();
    let skipped = len.simd_lt(f32x4::splat(1e-9)).to_bitmask();
    for (k, spring) in springs.iter().enumerate() {
        if skipped & (1 << k) == 0 {
            // SAFETY: as above; the springs share no particle.
            unsafe {
                *x.get(spring.a as usize) = moved_i[k];
                *x.get(spring.b as usize) = moved_j[k];
            }
        }
    }
}

/// Four-lane rows (x, y, z, 0) of the positions the springs are projected on.
#[derive(Default)]
struct Rows {
    x: Vec<f32x4>,
    x_prev: Vec<f32x4>,
}

/// One XPBD projection of every spring, group by group and [`LANES`]
/// springs of a group at a time, on `rows` of `x` and `x_prev`; the result
/// is written back to `x`.
fn project_springs(
    body: &Body,
    coefficients: &[f32x4],
    x: &mut [Vec3],
    x_prev: &[Vec3],
    rows: &mut Rows,
) {
    let row = |p: &Vec3| f32x4::new([p.x, p.y, p.z, 0.0]);
    rows.x.clear();
    rows.x.extend(x.iter().map(row));
    rows.x_prev.clear();
    rows.x_prev.extend(x_prev.iter().map(row));
    let colouring = body.colouring();
    let x_prev = &rows.x_prev;
    let moved = Disjoint::new(&mut rows.x);
    let group_range = |g: usize| colouring.ranges[g] as usize..colouring.ranges[g + 1] as usize;
    for_each_group(colouring.groups(), group_range, |r| {
        let springs = colouring.springs[r.clone()].chunks(LANES);
        for (springs, coefficients) in springs.zip(coefficients[r].chunks(LANES)) {
            // SAFETY: springs of one group share no particle, and each is visited once.
            unsafe { project_lanes(&moved, springs, coefficients, x_prev) };
        }
    });
    for (p, q) in x.iter_mut().zip(&rows.x) {
        let [qx, qy, qz, _] = q.to_array();
        *p = Vec3::new(qx, qy, qz);
    }
}

impl Xpbd {
    /// The same sub-steps with projective dynamics' global spring solve in
    /// place of the Gauss-Seidel projections (integrator `pd`).
    pub fn projective(substeps: usize) -> Self {
        Self {
            projective: Some(ProjectiveSolve::default()),
            ..Self::new(substeps)
        }
    }
}

impl Integrator for Xpbd {
    fn kind(&self) -> IntegratorKind {
        if self.projective.is_some() {
            IntegratorKind::Pd
        } else {
            IntegratorKind::Xpbd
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
        let h = frame.frame_dt / self.substeps as f32;
        let material = body.material();
        let decay = (-h * material.drag).exp();
        let gravity = Vec3::from(GRAVITY);
        // Impacts slower than gravity gives in two sub-steps do not bounce.
        let bounce_threshold = 2.0 * gravity.length() * h;
        let mass = body.mass();
        self.x_prev.resize(n, Vec3::ZERO);
        self.v_prev.resize(n, Vec3::ZERO);
        self.snapshot.resize(n, Vec3::ZERO);
        self.impulse.clear();
        self.impulse.resize(n * colliders, 0.0);
        self.clearance.clear();
        self.clearance.resize(n * colliders, Clearance::Unmeasured);
        match &mut self.projective {
            Some(solve) => solve.prepare(body, h),
            None => spring_coefficients(body, h, &mut self.coefficients),
        }
        let candidates = material
            .self_collision
            .then(|| Candidates::build(body, &state.x))
            .filter(|c| !c.is_empty());

        let pinned = |i: usize| body.is_pinned(i);
        let gravity_step = h * gravity;
        // Keeps particle i's sub-step start and predicts it under gravity and drag.
        let predict =
            |x: &mut Vec3, v: &mut Vec3, x_prev: &mut Vec3, v_prev: &mut Vec3, i: usize| {
                (*x_prev, *v_prev) = (*x, *v);
                if !pinned(i) {
                    *v = (*v + gravity_step) * decay;
                    *x += h * *v;
                }
            };
        let predict_all =
            |x: &mut [Vec3], v: &mut [Vec3], x_prev: &mut [Vec3], v_prev: &mut [Vec3]| {
                let (x, v) = (Disjoint::new(x), Disjoint::new(v));
                let (x_prev, v_prev) = (Disjoint::new(x_prev), Disjoint::new(v_prev));
                for_each_range(n, |range| {
                    for i in range {
                        // SAFETY: each particle index is visited once.
                        unsafe { predict(x.get(i), v.get(i), x_prev.get(i), v_prev.get(i), i) };
                    }
                });
            };
        predict_all(
            &mut state.x,
            &mut state.v,
            &mut self.x_prev,
            &mut self.v_prev,
        );
        for s in 0..self.substeps {
            let last = s + 1 == self.substeps;
            frame.body_poses_into((s + 1) as f32 / self.substeps as f32, &mut self.poses);
            match &mut self.projective {
                Some(solve) => solve.solve(body, &mut state.x),
                None => project_springs(
                    body,
                    &self.coefficients,
                    &mut state.x,
                    &self.x_prev,
                    &mut self.rows,
                ),
            }
            if let Some(candidates) = &candidates {
                self.snapshot.copy_from_slice(&state.x);
                let snapshot = &self.snapshot;
                let x = Disjoint::new(&mut state.x);
                for_each_range(n, |range| {
                    for i in range {
                        // SAFETY: each particle index is visited once.
                        unsafe { *x.get(i) = separated_position(body, candidates, snapshot, i) };
                    }
                });
            }
            // Contacts with friction, velocities from positions with restitution, and (without
            // self-collision, whose impulses come in between) the next sub-step's prediction.
            {
                let (x, v) = (Disjoint::new(&mut state.x), Disjoint::new(&mut state.v));
                let (x_prev, v_prev) = (
                    Disjoint::new(&mut self.x_prev),
                    Disjoint::new(&mut self.v_prev),
                );
                let impulse = Disjoint::new(&mut self.impulse);
                let clearance = Disjoint::new(&mut self.clearance);
                let contact = Contact {
                    frame,
                    poses: &self.poses,
                    material,
                    mass,
                    h,
                    bounce_threshold,
                };
                for_each_range(n, |range| {
                    for i in range {
                        // SAFETY: each particle index (and its rows per collider) is visited once.
                        let (xi, vi, xpi, vpi, row, clear) = unsafe {
                            let own = i * colliders..(i + 1) * colliders;
                            (
                                x.get(i),
                                v.get(i),
                                x_prev.get(i),
                                v_prev.get(i),
                                impulse.slice(own.clone()),
                                clearance.slice(own),
                            )
                        };
                        *vi = if pinned(i) {
                            Vec3::ZERO
                        } else {
                            contact.resolve(i, xi, (*xpi, *vpi), row, clear)
                        };
                        if candidates.is_none() && !last {
                            predict(xi, vi, xpi, vpi, i);
                        }
                    }
                });
            }
            if let Some(candidates) = &candidates {
                self.snapshot.copy_from_slice(&state.v);
                let (x, v_before) = (&state.x, &self.snapshot);
                let v = Disjoint::new(&mut state.v);
                for_each_range(n, |range| {
                    for i in range {
                        // SAFETY: each particle index is visited once.
                        unsafe { *v.get(i) = collision_velocity(body, candidates, x, v_before, i) };
                    }
                });
                if !last {
                    predict_all(
                        &mut state.x,
                        &mut state.v,
                        &mut self.x_prev,
                        &mut self.v_prev,
                    );
                }
            }
        }
        FrameReport {
            contact_force: contact_forces(&self.impulse, colliders, frame.frame_dt),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::SpringParams;

    /// A block of particles on a 1 cm lattice with springs to 2 cm, some
    /// pinned, moved off rest by a fixed pattern (and one spring's ends made
    /// to coincide, which the projection skips).
    fn moved_block() -> (Body, Vec<Vec3>, Vec<Vec3>) {
        let rest: Vec<Vec3> = (0..6 * 5 * 4)
            .map(|k| Vec3::new((k % 6) as f32, (k / 6 % 5) as f32, (k / 30) as f32) * 0.01)
            .collect();
        let mut body = Body::from_rest_positions(
            &rest,
            &SpringParams {
                radius: 0.02,
                ..SpringParams::default()
            },
            Material::default(),
        )
        .unwrap();
        body.pin(&[0, 7]).unwrap();
        let wobble = |i: usize, k: f32| (i as f32 * k).sin() * 0.002;
        let x_prev: Vec<Vec3> = body
            .rest()
            .iter()
            .enumerate()
            .map(|(i, p)| *p + Vec3::new(wobble(i, 1.3), wobble(i, 2.1), wobble(i, 0.7)))
            .collect();
        let mut x: Vec<Vec3> = x_prev
            .iter()
            .enumerate()
            .map(|(i, p)| *p + Vec3::new(wobble(i, 0.4), wobble(i, 3.3), wobble(i, 1.9)))
            .collect();
        let first = &body.colouring().springs[0];
        x[first.b as usize] = x[first.a as usize];
        (body, x, x_prev)
    }

    #[test]
    fn projection_in_lanes_is_the_scalar_one_bit_for_bit() {
        let (body, x_start, x_prev) = moved_block();
        let mut coefficients = Vec::new();
        spring_coefficients(&body, 1.0 / 30.0 / 32.0, &mut coefficients);
        let colouring = body.colouring();
        // Some group ends in a partial set of lanes.
        let group_len = |g: usize| (colouring.ranges[g + 1] - colouring.ranges[g]) as usize;
        assert!((0..colouring.groups()).any(|g| !group_len(g).is_multiple_of(LANES)));

        // The XPBD projection written out on plain three-float vectors.
        let mut one_at_a_time = x_start.clone();
        for (s, c) in colouring.springs.iter().zip(&coefficients) {
            let [_, gamma, step_i, step_j] = c.to_array();
            let (i, j) = (s.a as usize, s.b as usize);
            let (xi, xj) = (one_at_a_time[i], one_at_a_time[j]);
            let d = xj - xi;
            let len = d.length();
            if len < 1e-9 {
                continue;
            }
            let n = d / len;
            let relative_motion = n.dot((xj - x_prev[j]) - (xi - x_prev[i]));
            let dl = s.rest_length - len - gamma * relative_motion;
            one_at_a_time[i] = xi - (step_i * dl) * n;
            one_at_a_time[j] = xj + (step_j * dl) * n;
        }
        let mut in_lanes = x_start.clone();
        project_springs(
            &body,
            &coefficients,
            &mut in_lanes,
            &x_prev,
            &mut Rows::default(),
        );

        assert_ne!(one_at_a_time, x_start);
        let bits = |v: &[Vec3]| -> Vec<u32> {
            v.iter()
                .flat_map(|p| p.to_array().map(f32::to_bits))
                .collect()
        };
        assert_eq!(bits(&in_lanes), bits(&one_at_a_time));
    }
}
