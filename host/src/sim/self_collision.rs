//! Self-collision candidates: for each particle, the particles near it at the
//! start of a frame, less those that were close at rest (neighbours in the
//! material, never collided). Rebuilt once per frame, used by every sub-step.

use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

use super::body::Body;
use super::contact::{APPROACH_EPS, impact_response};

/// Per-particle candidate lists, in a fixed (sorted) order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Candidates {
    /// `offsets[i]..offsets[i + 1]` is particle `i`'s range of `others`.
    pub offsets: Vec<u32>,
    /// Candidate partners.
    pub others: Vec<u32>,
}

impl Candidates {
    /// Finds the candidates of every particle at positions `x`.
    pub fn build(body: &Body, x: &[Vec3]) -> Self {
        let material = body.material();
        let points: Vec<[f32; 3]> = x.iter().map(|p| p.to_array()).collect();
        let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(&points) else {
            return Self {
                offsets: vec![0; x.len() + 1],
                others: Vec::new(),
            };
        };
        let radius_sq = material.candidate_radius().powi(2);
        let exclude_sq = material.rest_exclusion_radius().powi(2);
        let rest = body.rest();
        let lists: Vec<Vec<u32>> = points
            .par_iter()
            .enumerate()
            .map(|(i, p)| {
                let mut found: Vec<u32> = tree
                    .query(p)
                    .within::<SquaredEuclidean<f32>>(radius_sq)
                    .unsorted()
                    .execute()
                    .into_iter()
                    .map(|hit| hit.item)
                    .filter(|&j| rest[i].distance_squared(rest[j as usize]) >= exclude_sq)
                    .collect();
                found.sort_unstable();
                found
            })
            .collect();
        let mut offsets = Vec::with_capacity(x.len() + 1);
        offsets.push(0u32);
        let mut others = Vec::with_capacity(lists.iter().map(Vec::len).sum());
        for list in lists {
            others.extend_from_slice(&list);
            offsets.push(others.len() as u32);
        }
        Self { offsets, others }
    }

    /// The candidates of particle `i`.
    #[inline]
    pub fn of(&self, i: usize) -> &[u32] {
        &self.others[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Whether no particle has a candidate.
    pub fn is_empty(&self) -> bool {
        self.others.is_empty()
    }
}

/// A partner closer to particle `i` than the collision distance.
struct Touching {
    j: usize,
    /// From `i` to `j`.
    offset: Vec3,
    distance: f32,
    /// The share of a correction that `i` takes: w_i / (w_i + w_j).
    share: f32,
}

/// The candidates of `i` closer than the collision distance (and not both pinned).
#[inline]
fn touching<'a>(
    body: &'a Body,
    candidates: &'a Candidates,
    x: &'a [Vec3],
    i: usize,
) -> impl Iterator<Item = Touching> + 'a {
    let limit = body.material().collision_dist;
    let w = body.inv_mass();
    candidates.of(i).iter().filter_map(move |&j| {
        let j = j as usize;
        let offset = x[j] - x[i];
        let distance = offset.length();
        (distance < limit && distance > 1e-9 && w[i] + w[j] > 0.0).then(|| Touching {
            j,
            offset,
            distance,
            share: w[i] / (w[i] + w[j]),
        })
    })
}

/// The mean of `changes`, or zero when there are none.
#[inline]
fn mean(changes: impl Iterator<Item = Vec3>) -> Vec3 {
    let (sum, count) = changes.fold((Vec3::ZERO, 0u32), |(s, c), d| (s + d, c + 1));
    if count == 0 {
        Vec3::ZERO
    } else {
        sum / count as f32
    }
}

/// PhysTwin's self-collision response of particle `i`: its velocity after the
/// mean impulse over all approaching partners closer than the collision
/// distance, computed from positions `x` and velocities `v_before`.
#[inline]
pub fn collision_velocity(
    body: &Body,
    candidates: &Candidates,
    x: &[Vec3],
    v_before: &[Vec3],
    i: usize,
) -> Vec3 {
    let m = body.material();
    let impulses = touching(body, candidates, x, i).filter_map(|t| {
        let v_rel = v_before[t.j] - v_before[i];
        // Partner j meets i as a particle meets a surface whose normal is the offset.
        (t.offset.dot(v_rel) < -APPROACH_EPS).then(|| {
            let new_rel = impact_response(
                v_rel,
                t.offset / t.distance,
                m.self_elasticity,
                m.self_friction,
            );
            (new_rel - v_rel) * t.share
        })
    });
    v_before[i] - mean(impulses)
}

/// Where particle `i` goes when pushed out of every partner closer than the
/// collision distance: the mean of the mass-weighted separations, computed
/// from positions `x`.
#[inline]
pub fn separated_position(body: &Body, candidates: &Candidates, x: &[Vec3], i: usize) -> Vec3 {
    let gap = body.material().collision_dist;
    let pushes = touching(body, candidates, x, i)
        .map(|t| t.offset * (-(gap - t.distance) / t.distance * t.share));
    x[i] + mean(pushes)
}
