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

use super::body::{Body, ParticleState};
use super::clearance::Clearance;
use super::contact::friction_scale;
use super::integrator::{FrameReport, Integrator, IntegratorKind, contact_forces};
use super::material::{ContactRule, GRAVITY, Material};
use super::parallel::{Disjoint, for_each_group, for_each_range};
use super::projective::ProjectiveSolve;
use super::rigid_world::FrameMotion;
use super::self_collision::{Candidates, collision_velocity, separated_position};
use super::simd::SimdLevel;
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
    /// The SIMD level of its spring projection.
    simd: SimdLevel,
    x_prev: Vec<Vec3>,
    v_prev: Vec<Vec3>,
    snapshot: Vec<Vec3>,
    impulse: Vec<f32>,
    /// Per particle and collider, how far it stood from the collider.
    clearance: Vec<Clearance>,
    coefficients: Vec<[f32; 4]>,
    rows: Rows,
    poses: Vec<Pose>,
    /// The global spring solve that replaces the projections, for `pd`.
    projective: Option<ProjectiveSolve>,
}

impl Xpbd {
    /// An integrator taking `substeps` sub-steps per frame, its projection
    /// at `simd` (a level the CPU has).
    pub fn new(substeps: usize, simd: SimdLevel) -> Self {
        Self {
            projective: None,
            substeps: substeps.max(1),
            simd,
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
fn spring_coefficients(body: &Body, h: f32, out: &mut Vec<[f32; 4]>) {
    let w = body.inv_mass();
    let dashpot = body.material().dashpot;
    out.clear();
    out.extend(body.colouring().springs.iter().map(|s| {
        let (wi, wj) = (w[s.a as usize], w[s.b as usize]);
        if !s.compliance.is_finite() || wi + wj == 0.0 {
            return [s.rest_length, 0.0, 0.0, 0.0];
        }
        let gamma = s.compliance * dashpot / h;
        let inv_denominator = 1.0 / ((1.0 + gamma) * (wi + wj) + s.compliance / (h * h));
        [
            s.rest_length,
            gamma,
            wi * inv_denominator,
            wj * inv_denominator,
        ]
    }));
}

/// A point (x, y, z) and a spare zero: positions as the projection reads
/// and writes them, one 16-byte load or store a particle.
type Row = [f32; 4];

/// One XPBD projection of each of `springs` (at most `L`, sharing no
/// particle) with its `coefficients`, on positions `x` and the sub-step's
/// start `x_prev`, one spring per lane. Every lane sees the same IEEE
/// operations in the same order as the scalar [`Vec3`] projection, so the
/// result is the same bit for bit at every lane count.
///
/// # Safety
/// No other reference to the springs' particles may be alive.
#[inline(always)]
unsafe fn project_lanes<const L: usize>(
    x: &Disjoint<Row>,
    springs: &[PackedSpring],
    coefficients: &[[f32; 4]],
    x_prev: &[Row],
) {
    // Both ends now and at the sub-step's start, coordinate by coordinate,
    // and the coefficients; absent lanes zero.
    let mut ends = [[[0.0f32; L]; 3]; 4];
    let mut c = [[0.0f32; L]; 4];
    for (k, (spring, coefficient)) in springs.iter().zip(coefficients).enumerate() {
        let (i, j) = (spring.a as usize, spring.b as usize);
        // SAFETY: the caller holds no other reference to the springs' particles.
        let rows = unsafe { [*x.get(i), *x.get(j), x_prev[i], x_prev[j]] };
        for (end, row) in ends.iter_mut().zip(rows) {
            for axis in 0..3 {
                end[axis][k] = row[axis];
            }
        }
        for (term, value) in c.iter_mut().zip(coefficient) {
            term[k] = *value;
        }
    }
    let [xi, xj, pi, pj] = ends;
    let [rest, gamma, step_i, step_j] = c;
    let mut moved = [[[0.0f32; L]; 3]; 2];
    let mut skipped = [false; L];
    for k in 0..L {
        let d = [
            xj[0][k] - xi[0][k],
            xj[1][k] - xi[1][k],
            xj[2][k] - xi[2][k],
        ];
        let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let n = [d[0] / len, d[1] / len, d[2] / len];
        let motion = |a: usize| (xj[a][k] - pj[a][k]) - (xi[a][k] - pi[a][k]);
        let relative_motion = n[0] * motion(0) + n[1] * motion(1) + n[2] * motion(2);
        let dl = rest[k] - len - gamma[k] * relative_motion;
        let (push_i, push_j) = (step_i[k] * dl, step_j[k] * dl);
        for a in 0..3 {
            moved[0][a][k] = xi[a][k] - n[a] * push_i;
            moved[1][a][k] = xj[a][k] + n[a] * push_j;
        }
        skipped[k] = len < 1e-9;
    }
    for (k, spring) in springs.iter().enumerate() {
        if !skipped[k] {
            let row = |end: usize| [moved[end][0][k], moved[end][1][k], moved[end][2][k], 0.0];
            // SAFETY: as above; the springs share no particle.
            unsafe {
                *x.get(spring.a as usize) = row(0);
                *x.get(spring.b as usize) = row(1);
            }
        }
    }
}

/// Projects `springs` (of one colour group) `L` at a time.
///
/// # Safety
/// No other reference to the springs' particles may be alive.
#[inline(always)]
unsafe fn project_chunks<const L: usize>(
    x: &Disjoint<Row>,
    springs: &[PackedSpring],
    coefficients: &[[f32; 4]],
    x_prev: &[Row],
) {
    for (springs, coefficients) in springs.chunks(L).zip(coefficients.chunks(L)) {
        // SAFETY: as this function's contract.
        unsafe { project_lanes::<L>(x, springs, coefficients, x_prev) };
    }
}

/// [`project_chunks`] at 16 lanes.
///
/// # Safety
/// As [`project_chunks`], with AVX-512 F.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn project_avx512(x: &Disjoint<Row>, s: &[PackedSpring], c: &[[f32; 4]], p: &[Row]) {
    // SAFETY: as this function's contract.
    unsafe { project_chunks::<16>(x, s, c, p) }
}

/// [`project_chunks`] at 8 lanes.
///
/// # Safety
/// As [`project_chunks`], with AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn project_avx2(x: &Disjoint<Row>, s: &[PackedSpring], c: &[[f32; 4]], p: &[Row]) {
    // SAFETY: as this function's contract.
    unsafe { project_chunks::<8>(x, s, c, p) }
}

/// Positions as rows, which the projection reads and writes.
#[derive(Default)]
struct Rows {
    x: Vec<Row>,
    x_prev: Vec<Row>,
}

/// One XPBD projection of every spring, group by group and as many
/// springs of a group at a time as `level` has lanes, on `rows` of `x` and
/// `x_prev`; the result is written back to `x`.
fn project_springs(
    level: SimdLevel,
    body: &Body,
    coefficients: &[[f32; 4]],
    x: &mut [Vec3],
    x_prev: &[Vec3],
    rows: &mut Rows,
) {
    assert!(
        level.is_available(),
        "SIMD level {level} is not available on this CPU"
    );
    let row = |p: &Vec3| [p.x, p.y, p.z, 0.0];
    rows.x.clear();
    rows.x.extend(x.iter().map(row));
    rows.x_prev.clear();
    rows.x_prev.extend(x_prev.iter().map(row));
    let colouring = body.colouring();
    let x_prev = &rows.x_prev;
    let moved = Disjoint::new(&mut rows.x);
    let group_range = |g: usize| colouring.ranges[g] as usize..colouring.ranges[g + 1] as usize;
    for_each_group(colouring.groups(), group_range, |r| {
        let (springs, coefficients) = (&colouring.springs[r.clone()], &coefficients[r]);
        // SAFETY: springs of one group share no particle, each is visited
        // once, and the level was checked above.
        unsafe {
            match level {
                #[cfg(target_arch = "x86_64")]
                SimdLevel::Avx512 => project_avx512(&moved, springs, coefficients, x_prev),
                #[cfg(target_arch = "x86_64")]
                SimdLevel::Avx2 => project_avx2(&moved, springs, coefficients, x_prev),
                _ => project_chunks::<4>(&moved, springs, coefficients, x_prev),
            }
        }
    });
    for (p, q) in x.iter_mut().zip(&rows.x) {
        *p = Vec3::new(q[0], q[1], q[2]);
    }
}

impl Xpbd {
    /// The same sub-steps with projective dynamics' global spring solve in
    /// place of the Gauss-Seidel projections (integrator `pd`).
    pub fn projective(substeps: usize, simd: SimdLevel) -> Self {
        Self {
            projective: Some(ProjectiveSolve::default()),
            ..Self::new(substeps, simd)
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
                    self.simd,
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
        assert!((0..colouring.groups()).any(|g| !group_len(g).is_multiple_of(16)));

        // The XPBD projection written out on plain three-float vectors.
        let mut one_at_a_time = x_start.clone();
        for (s, c) in colouring.springs.iter().zip(&coefficients) {
            let [_, gamma, step_i, step_j] = *c;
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
        assert_ne!(one_at_a_time, x_start);
        let bits = |v: &[Vec3]| -> Vec<u32> {
            v.iter()
                .flat_map(|p| p.to_array().map(f32::to_bits))
                .collect()
        };
        for level in SimdLevel::available() {
            let mut in_lanes = x_start.clone();
            project_springs(
                level,
                &body,
                &coefficients,
                &mut in_lanes,
                &x_prev,
                &mut Rows::default(),
            );
            assert_eq!(bits(&in_lanes), bits(&one_at_a_time), "at {level}");
        }
    }
}
