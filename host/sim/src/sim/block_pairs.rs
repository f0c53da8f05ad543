//! Broad phase of the self-collision candidate search: particles in blocks
//! of consecutive storage slots (spatially compact, since a body stores its
//! particles in Morton order), and the pairs of blocks that can hold a
//! candidate at all. A pair of blocks whose every particle pair is closer at
//! rest than the rest exclusion radius never does, whatever the state, so it
//! is dropped once per body; the rest keep a mask of their particle pairs
//! that are far apart at rest, and are tested each frame by bounding box.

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

/// Two blocks `[a, b]` (a <= b) and which of their particle pairs are at
/// least the exclusion radius apart at rest.
#[derive(Clone, Debug, PartialEq)]
pub struct BlockPair {
    /// The two blocks.
    pub blocks: [u32; 2],
    /// Bit `BLOCK * p + q` is set when particle `p` of block `a` and
    /// particle `q` of block `b` are far apart at rest (within one block,
    /// only for `p < q`).
    far_at_rest: [u64; BLOCK * BLOCK / 64],
}

impl BlockPair {
    /// The particle pairs `[i, j]` (storage slots, i < j) far apart at rest,
    /// in increasing order.
    pub fn far_pairs(&self) -> impl Iterator<Item = [usize; 2]> + '_ {
        let [a, b] = self.blocks.map(|k| k as usize * BLOCK);
        self.far_at_rest
            .iter()
            .enumerate()
            .flat_map(move |(word, &bits)| {
                let mut left = bits;
                std::iter::from_fn(move || {
                    (left != 0).then(|| {
                        let bit = word * 64 + left.trailing_zeros() as usize;
                        left &= left - 1;
                        [a + bit / BLOCK, b + bit % BLOCK]
                    })
                })
            })
    }
}

/// The block pairs that hold a pair of particles at least the exclusion
/// radius apart at rest, in increasing order, each with those pairs marked.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockPairs {
    pairs: Vec<BlockPair>,
}

impl BlockPairs {
    /// The block pairs of a body with rest positions `rest` and rest
    /// exclusion radius `exclusion`. A pair of particles is far apart when
    /// its squared distance, as `Vec3::distance_squared` computes it, is at
    /// least the radius squared.
    pub fn new(rest: &[Vec3], exclusion: f32) -> Self {
        let boxes = block_boxes(rest);
        let exclusion_sq = exclusion.powi(2);
        let block = |k: usize| k * BLOCK..((k + 1) * BLOCK).min(rest.len());
        let pairs = (0..boxes.len())
            .flat_map(|a| (a..boxes.len()).map(move |b| [a, b]))
            .filter(|&[a, b]| box_span_squared(&boxes[a], &boxes[b]) >= exclusion_sq)
            .filter_map(|[a, b]| {
                let mut far_at_rest = [0u64; BLOCK * BLOCK / 64];
                for i in block(a) {
                    let others = if a == b { i + 1 } else { block(b).start };
                    for j in others..block(b).end {
                        if rest[i].distance_squared(rest[j]) >= exclusion_sq {
                            let bit = (i - block(a).start) * BLOCK + (j - block(b).start);
                            far_at_rest[bit / 64] |= 1 << (bit % 64);
                        }
                    }
                }
                far_at_rest.iter().any(|&w| w != 0).then_some(BlockPair {
                    blocks: [a as u32, b as u32],
                    far_at_rest,
                })
            })
            .collect();
        Self { pairs }
    }

    /// The block pairs, in increasing order.
    pub fn pairs(&self) -> &[BlockPair] {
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
        let blocks = |exclusion| {
            BlockPairs::new(&rest, exclusion)
                .pairs()
                .iter()
                .map(|p| p.blocks)
                .collect::<Vec<_>>()
        };
        assert_eq!(blocks(0.025), [[0, 1]]);
        assert_eq!(blocks(0.001), [[0, 0], [0, 1], [1, 1]]);
    }

    #[test]
    fn the_far_pairs_are_every_pair_far_apart_at_rest() {
        // A partial last block, and a radius that splits most block pairs.
        let rest = points(3 * BLOCK + 5, 11);
        let exclusion = 0.06;
        let marked: Vec<[usize; 2]> = BlockPairs::new(&rest, exclusion)
            .pairs()
            .iter()
            .flat_map(|p| p.far_pairs().collect::<Vec<_>>())
            .collect();
        let mut by_definition = Vec::new();
        for a in 0..4 {
            for b in a..4 {
                for i in a * BLOCK..((a + 1) * BLOCK).min(rest.len()) {
                    for j in b * BLOCK..((b + 1) * BLOCK).min(rest.len()) {
                        if i < j && rest[i].distance_squared(rest[j]) >= exclusion * exclusion {
                            by_definition.push([i, j]);
                        }
                    }
                }
            }
        }
        assert!(by_definition.len() > 100 && by_definition.len() < 1000);
        assert_eq!(marked, by_definition, "in order, and none missed or extra");
    }
}
