//! Broad phase of the self-collision candidate search: particles in blocks
//! of consecutive storage slots (spatially compact, since a body stores its
//! particles in Morton order), and the pairs of blocks that can hold a
//! candidate at all. A pair of blocks whose every particle pair is closer at
//! rest than the rest exclusion radius never does, whatever the state, so it
//! is dropped once per body; the rest are tested each frame by bounding box.

use glam::Vec3;

use super::spatial_sort::bounds;

/// Particles per block.
pub const BLOCK: usize = 16;

/// Squared distances are summed as glam's `Vec3::dot` sums them (x, then y,
/// then z), so a bound computed from box corners rounds on the same side as
/// the particle distances it bounds.
#[inline]
fn sum_of_squares(d: Vec3) -> f32 {
    d.x * d.x + d.y * d.y + d.z * d.z
}

/// The axis-aligned bounding box of each block of `x`, as (low, high) corners.
pub fn block_boxes(x: &[Vec3]) -> Vec<(Vec3, Vec3)> {
    x.chunks(BLOCK).map(bounds).collect()
}

/// A lower bound of the squared distance between any point of box `a` and
/// any point of box `b` (zero when they overlap). Every subtraction is one a
/// particle pair's own distance dominates, and rounding is monotone, so the
/// bound never exceeds a pair's squared distance as `Vec3::distance_squared`
/// computes it.
#[inline]
pub fn box_gap_squared(a: &(Vec3, Vec3), b: &(Vec3, Vec3)) -> f32 {
    let gap = (b.0 - a.1).max(a.0 - b.1).max(Vec3::ZERO);
    sum_of_squares(gap)
}

/// An upper bound of the squared distance between a point of box `a` and a
/// point of box `b`, in the same rounding sense as [`box_gap_squared`].
#[inline]
fn box_span_squared(a: &(Vec3, Vec3), b: &(Vec3, Vec3)) -> f32 {
    let span = (b.1 - a.0).abs().max((a.1 - b.0).abs());
    sum_of_squares(span)
}

/// The block pairs `[a, b]` (a <= b) that may hold a pair of particles at
/// least the exclusion radius apart at rest, in increasing order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockPairs {
    pairs: Vec<[u32; 2]>,
}

impl BlockPairs {
    /// The block pairs of a body with rest positions `rest` and rest
    /// exclusion radius `exclusion`.
    pub fn new(rest: &[Vec3], exclusion: f32) -> Self {
        let boxes = block_boxes(rest);
        let exclusion_sq = exclusion * exclusion;
        let pairs = (0..boxes.len())
            .flat_map(|a| (a..boxes.len()).map(move |b| [a as u32, b as u32]))
            .filter(|&[a, b]| {
                box_span_squared(&boxes[a as usize], &boxes[b as usize]) >= exclusion_sq
            })
            .collect();
        Self { pairs }
    }

    /// The block pairs, in increasing order.
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn points(n: usize, seed: u32) -> Vec<Vec3> {
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (s >> 8) as f32 / (1u32 << 24) as f32
        };
        (0..n)
            .map(|_| Vec3::new(next(), next(), next()) * 0.1)
            .collect()
    }

    #[test]
    fn box_bounds_hold_for_every_particle_pair() {
        let x = points(3 * BLOCK + 5, 7);
        let boxes = block_boxes(&x);
        assert_eq!(boxes.len(), 4);
        for (a, block_a) in x.chunks(BLOCK).enumerate() {
            for (b, block_b) in x.chunks(BLOCK).enumerate() {
                let (gap, span) = (
                    box_gap_squared(&boxes[a], &boxes[b]),
                    box_span_squared(&boxes[a], &boxes[b]),
                );
                for p in block_a {
                    for q in block_b {
                        let d = p.distance_squared(*q);
                        assert!(gap <= d && d <= span, "{gap} <= {d} <= {span}");
                    }
                }
            }
        }
    }

    #[test]
    fn drops_only_pairs_of_blocks_close_at_rest() {
        // Two tight clusters 1 m apart, one block each: each with itself is
        // close at rest, the two together are not.
        let mut rest: Vec<Vec3> = (0..BLOCK).map(|i| Vec3::splat(i as f32 * 1e-4)).collect();
        rest.extend((0..BLOCK).map(|i| Vec3::new(1.0, 0.0, 0.0) + Vec3::splat(i as f32 * 1e-4)));
        assert_eq!(BlockPairs::new(&rest, 0.025).pairs(), &[[0, 1]]);
        assert_eq!(
            BlockPairs::new(&rest, 0.001).pairs(),
            &[[0, 0], [0, 1], [1, 1]]
        );
    }
}
