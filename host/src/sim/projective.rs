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
use faer::sparse::{SparseColMat, Triplet};
use glam::Vec3;

use super::body::Body;
use super::parallel::{Disjoint, for_each_range};

/// Weight tying a pinned particle to where it is, against m / h^2 ~ 1e6.
const PIN_WEIGHT: f64 = 1e12;

/// What a factor was made for: a body and a sub-step length.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Key {
    particles: usize,
    springs: usize,
    h: f32,
    pinned: usize,
    stiffness: f64,
}

impl Key {
    fn of(body: &Body, h: f32) -> Self {
        Self {
            particles: body.len(),
            springs: body.springs().len(),
            h,
            pinned: (0..body.len()).filter(|&i| body.is_pinned(i)).count(),
            stiffness: body.stiffness().iter().map(|&y| y as f64).sum(),
        }
    }
}

/// The factored system of one body and its scratch.
pub struct ProjectiveSolve {
    factor: Option<(Key, faer::sparse::linalg::solvers::Llt<usize, f64>)>,
    /// Per spring, k times the rest-length configuration of its ends' difference.
    pulls: Vec<Vec3>,
    /// The same, in second-end order (see [`super::springs::Incidence`]).
    pulls_by_second: Vec<Vec3>,
    gathered: Vec<[f64; 3]>,
    rhs: faer::Mat<f64>,
}

impl Default for ProjectiveSolve {
    fn default() -> Self {
        Self {
            factor: None,
            pulls: Vec::new(),
            pulls_by_second: Vec::new(),
            gathered: Vec::new(),
            rhs: faer::Mat::zeros(0, 3),
        }
    }
}

/// Per spring k = Y / L0 (zero for a spring of no stiffness).
fn spring_constant(body: &Body, s: usize) -> f64 {
    let y = body.stiffness()[s] as f64;
    let l0 = body.springs().rest_length[s] as f64;
    if y > 0.0 && l0 > 0.0 { y / l0 } else { 0.0 }
}

impl ProjectiveSolve {
    /// Factors `M / h^2 + L` for `body` unless the factor at hand is for it.
    pub fn prepare(&mut self, body: &Body, h: f32) {
        let key = Key::of(body, h);
        if self.factor.as_ref().is_some_and(|(k, _)| *k == key) {
            return;
        }
        let n = body.len();
        let springs = body.springs();
        let inertia = 1.0 / (h as f64 * h as f64);
        let mut triplets = Vec::with_capacity(n + 3 * springs.len());
        for i in 0..n {
            let pin = if body.is_pinned(i) { PIN_WEIGHT } else { 0.0 };
            triplets.push(Triplet::new(i, i, body.mass()[i] as f64 * inertia + pin));
        }
        for s in 0..springs.len() {
            let k = spring_constant(body, s);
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
        self.factor = Some((key, llt));
        self.rhs = faer::Mat::zeros(n, 3);
    }

    /// One local-global iteration from the predicted positions `x`, in
    /// place, with the factor [`ProjectiveSolve::prepare`] made for `body` and `h`.
    pub fn solve(&mut self, body: &Body, h: f32, x: &mut [Vec3]) {
        let springs = body.springs();
        let stiffness = body.stiffness();
        let incidence = body.incidence();
        self.pulls.resize(springs.len(), Vec3::ZERO);
        self.pulls_by_second.resize(springs.len(), Vec3::ZERO);
        {
            let pulls = Disjoint::new(&mut self.pulls);
            let by_second = Disjoint::new(&mut self.pulls_by_second);
            let x = &*x;
            for_each_range(springs.len(), |range| {
                for s in range {
                    let d = x[springs.b[s] as usize] - x[springs.a[s] as usize];
                    let len = d.length();
                    let (y, l0) = (stiffness[s], springs.rest_length[s]);
                    let pull = if len > 1e-9 && y > 0.0 && l0 > 0.0 {
                        d * (y / len)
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
        let inertia = 1.0 / (h as f64 * h as f64);
        let (pulls, by_second) = (&self.pulls, &self.pulls_by_second);
        let n = body.len();
        self.gathered.resize(n, [0.0; 3]);
        {
            let out = Disjoint::new(&mut self.gathered);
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
                    let weight = body.mass()[i] as f64 * inertia
                        + if body.is_pinned(i) { PIN_WEIGHT } else { 0.0 };
                    let p = x[i];
                    // SAFETY: each particle index is visited once.
                    unsafe {
                        *out.get(i) = [
                            weight * p.x as f64 + sum.x as f64,
                            weight * p.y as f64 + sum.y as f64,
                            weight * p.z as f64 + sum.z as f64,
                        ]
                    };
                }
            });
        }
        for (i, row) in self.gathered.iter().enumerate() {
            for (c, v) in row.iter().enumerate() {
                self.rhs[(i, c)] = *v;
            }
        }
        let (_, llt) = self.factor.as_ref().expect("prepared above");
        llt.solve_in_place(self.rhs.as_mut());
        for (i, p) in x
            .iter_mut()
            .enumerate()
            .filter(|(i, _)| !body.is_pinned(*i))
        {
            *p = Vec3::new(
                self.rhs[(i, 0)] as f32,
                self.rhs[(i, 1)] as f32,
                self.rhs[(i, 2)] as f32,
            );
        }
    }
}
