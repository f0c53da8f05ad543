//! The spring step of projective dynamics (Bouaziz et al. 2014), one
//! local-global iteration per sub-step: each spring's nearest rest-length
//! configuration from the predicted positions, then one solve of
//! `(M / h^2 + L) x = M / h^2 x_pred + sum_s k_s A_s^T p_s` with the
//! spring Laplacian `L` (k = Y / L0, PhysTwin's force per metre) factored
//! once per body and sub-step length. The global solve carries a load
//! across the whole body in one step, so a body at rest sits at the
//! springs' static equilibrium whatever the sub-step count, where one
//! Gauss-Seidel sweep per sub-step leaves it softer the longer the chain.
//! Dashpots are left to the implicit step's own damping.

use faer::Side;
use faer::prelude::Solve;
use faer::sparse::linalg::solvers::Llt;
use faer::sparse::{SparseColMat, Triplet};
use glam::Vec3;
use std::hash::{Hash, Hasher};

use super::body::Body;
use super::parallel::{Disjoint, for_each_range};

/// Weight tying a pinned particle to where it is, against m / h^2 ~ 1e6.
const PIN_WEIGHT: f64 = 1e12;

/// A fingerprint of everything the system depends on: the sub-step length,
/// masses, pins, and each spring's ends and constant.
fn fingerprint(body: &Body, h: f32) -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    h.to_bits().hash(&mut hasher);
    for i in 0..body.len() {
        (body.mass()[i].to_bits(), body.is_pinned(i)).hash(&mut hasher);
    }
    let springs = body.springs();
    springs.a.hash(&mut hasher);
    springs.b.hash(&mut hasher);
    for s in 0..springs.len() {
        spring_constant(body, s).to_bits().hash(&mut hasher);
    }
    hasher.finish()
}

/// Spring `s`'s k = Y / L0 (rest lengths are positive by construction).
fn spring_constant(body: &Body, s: usize) -> f32 {
    body.stiffness()[s] * body.inv_rest_length()[s]
}

/// The factored system of one body and sub-step length.
struct Factor {
    fingerprint: u64,
    llt: Llt<usize, f64>,
    /// Each particle's diagonal weight on its predicted position: m / h^2,
    /// plus [`PIN_WEIGHT`] when pinned.
    weight: Vec<f64>,
}

/// The factored system and the scratch of one local-global iteration.
#[derive(Default)]
pub struct ProjectiveSolve {
    factor: Option<Factor>,
    /// Per spring, k times the rest-length configuration of its ends' difference.
    pulls: Vec<Vec3>,
    /// The same, in second-end order (see [`super::springs::Incidence`]).
    pulls_by_second: Vec<Vec3>,
    /// The right-hand side, then the solution: x, y and z columns of N each.
    rhs: Vec<f64>,
}

impl ProjectiveSolve {
    /// Factors `M / h^2 + L` for `body` unless the factor at hand is for it.
    pub fn prepare(&mut self, body: &Body, h: f32) {
        let fingerprint = fingerprint(body, h);
        if self
            .factor
            .as_ref()
            .is_some_and(|f| f.fingerprint == fingerprint)
        {
            return;
        }
        let n = body.len();
        let springs = body.springs();
        let inertia = 1.0 / (h as f64 * h as f64);
        let weight: Vec<f64> = (0..n)
            .map(|i| {
                let pin = if body.is_pinned(i) { PIN_WEIGHT } else { 0.0 };
                body.mass()[i] as f64 * inertia + pin
            })
            .collect();
        let mut triplets = Vec::with_capacity(n + 3 * springs.len());
        triplets.extend(
            weight
                .iter()
                .enumerate()
                .map(|(i, w)| Triplet::new(i, i, *w)),
        );
        for s in 0..springs.len() {
            let k = spring_constant(body, s) as f64;
            let (a, b) = (springs.a[s] as usize, springs.b[s] as usize);
            triplets.push(Triplet::new(a, a, k));
            triplets.push(Triplet::new(b, b, k));
            // The lower triangle: row b > column a.
            triplets.push(Triplet::new(b, a, -k));
        }
        let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &triplets)
            .expect("spring ends are particle indices");
        let llt = matrix
            .sp_cholesky(Side::Lower)
            .expect("M / h^2 + L is positive definite for positive masses");
        self.factor = Some(Factor {
            fingerprint,
            llt,
            weight,
        });
    }

    /// One local-global iteration from the predicted positions `x`, in
    /// place, with the factor [`ProjectiveSolve::prepare`] made for `body`.
    pub fn solve(&mut self, body: &Body, x: &mut [Vec3]) {
        let factor = self.factor.as_ref().expect("prepare comes first");
        let springs = body.springs();
        let stiffness = body.stiffness();
        let incidence = body.incidence();
        let n = body.len();
        self.pulls.resize(springs.len(), Vec3::ZERO);
        self.pulls_by_second.resize(springs.len(), Vec3::ZERO);
        self.rhs.resize(3 * n, 0.0);
        {
            let pulls = Disjoint::new(&mut self.pulls);
            let by_second = Disjoint::new(&mut self.pulls_by_second);
            let x = &*x;
            for_each_range(springs.len(), |range| {
                for s in range {
                    let d = x[springs.b[s] as usize] - x[springs.a[s] as usize];
                    let len = d.length();
                    let pull = if len > 1e-9 {
                        d * (stiffness[s] / len)
                    } else {
                        Vec3::ZERO
                    };
                    // SAFETY: each spring index, and so each second-end slot, is visited once.
                    unsafe {
                        *pulls.get(s) = pull;
                        *by_second.get(incidence.second_slot[s] as usize) = pull;
                    }
                }
            });
        }
        {
            let (pulls, by_second) = (&self.pulls, &self.pulls_by_second);
            let rhs = Disjoint::new(&mut self.rhs);
            let x = &*x;
            for_each_range(n, |range| {
                for i in range {
                    let mut sum = Vec3::ZERO;
                    for s in incidence.first_end(i) {
                        sum -= pulls[s];
                    }
                    for slot in incidence.second_end(i) {
                        sum += by_second[slot];
                    }
                    let w = factor.weight[i];
                    for (c, (p, f)) in x[i].to_array().into_iter().zip(sum.to_array()).enumerate() {
                        // SAFETY: each particle index, and so each of its three rows, is visited once.
                        unsafe { *rhs.get(c * n + i) = w * p as f64 + f as f64 };
                    }
                }
            });
        }
        factor
            .llt
            .solve_in_place(faer::MatMut::from_column_major_slice_mut(
                &mut self.rhs,
                n,
                3,
            ));
        for (i, p) in x.iter_mut().enumerate() {
            if !body.is_pinned(i) {
                let r = &self.rhs;
                *p = Vec3::new(r[i] as f32, r[n + i] as f32, r[2 * n + i] as f32);
            }
        }
    }
}
