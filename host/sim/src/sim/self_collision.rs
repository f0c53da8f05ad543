//! Self-collision candidates: for each particle, the particles near it at the
//! start of a frame, less those that were close at rest (neighbours in the
//! material, never collided). Rebuilt once per frame, used by every sub-step;
//! the search is pruned by [`super::block_pairs`].

use glam::Vec3;
use rayon::prelude::*;

use super::block_pairs::{block_boxes, box_gap_squared};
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
    /// Finds the candidates of every particle at positions `x`: the particles
    /// within the candidate radius (inclusive) that are at least the rest
    /// exclusion radius away at rest. Only the body's [`super::block_pairs::BlockPairs`] whose
    /// boxes come within the radius are searched, over the particle pairs
    /// each marks as far apart at rest.
    pub fn build(body: &Body, x: &[Vec3]) -> Self {
        let radius_sq = body.material().candidate_radius().powi(2);
        let boxes = block_boxes(x);
        let found: Vec<[u32; 2]> = body
            .block_pairs()
            .pairs()
            .par_iter()
            .filter(|pair| {
                let [a, b] = pair.blocks.map(|k| k as usize);
                box_gap_squared(&boxes[a], &boxes[b]) <= radius_sq
            })
            .flat_map_iter(|pair| {
                pair.far_pairs()
                    .filter(|&[i, j]| x[i].distance_squared(x[j]) <= radius_sq)
                    .map(|[i, j]| [i as u32, j as u32])
            })
            .collect();
        let mut offsets = vec![0u32; x.len() + 1];
        for &[i, j] in &found {
            offsets[i as usize + 1] += 1;
            offsets[j as usize + 1] += 1;
        }
        for i in 0..x.len() {
            offsets[i + 1] += offsets[i];
        }
        let mut filled = offsets.clone();
        let mut others = vec![0u32; found.len() * 2];
        for &[i, j] in &found {
            for (from, to) in [(i, j), (j, i)] {
                others[filled[from as usize] as usize] = to;
                filled[from as usize] += 1;
            }
        }
        for i in 0..x.len() {
            others[offsets[i] as usize..offsets[i + 1] as usize].sort_unstable();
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::{Material, SpringParams};

    /// A 2 x 2 x 80 strip on a 5 mm lattice, folded in half at its middle so
    /// that the two halves lie 4-12 mm apart: far at rest, close now.
    fn folded_strip() -> (Body, Vec<Vec3>) {
        let rest: Vec<Vec3> = (0..320)
            .map(|k| Vec3::new((k % 2) as f32, (k / 2 % 2) as f32, (k / 4) as f32) * 0.005)
            .collect();
        let params = SpringParams {
            radius: 0.008,
            ..SpringParams::default()
        };
        let body = Body::from_rest_positions(&rest, &params, Material::default()).unwrap();
        let fold = |p: &Vec3| {
            let middle = 0.2;
            if p.z <= middle {
                *p
            } else {
                Vec3::new(p.x + 0.009, p.y, 2.0 * middle - p.z)
            }
        };
        let x = body.rest().iter().map(fold).collect();
        (body, x)
    }

    #[test]
    fn candidates_are_every_pair_close_now_and_far_at_rest() {
        let (body, x) = folded_strip();
        let m = body.material();
        let (radius_sq, exclude_sq) = (
            m.candidate_radius().powi(2),
            m.rest_exclusion_radius().powi(2),
        );
        let rest = body.rest();
        let candidates = Candidates::build(&body, &x);
        let mut total = 0;
        for i in 0..x.len() {
            let expected: Vec<u32> = (0..x.len())
                .filter(|&j| {
                    x[i].distance_squared(x[j]) <= radius_sq
                        && rest[i].distance_squared(rest[j]) >= exclude_sq
                })
                .map(|j| j as u32)
                .collect();
            assert_eq!(candidates.of(i), expected, "particle {i}");
            total += expected.len();
        }
        assert!(total > 1000, "the fold brings {total} candidate slots");
    }
}
