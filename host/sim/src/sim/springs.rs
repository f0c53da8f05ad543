//! Springs between particles: topology, rest lengths and stiffness, and how
//! they are built from a rest configuration.

use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use std::num::NonZeroUsize;
use std::ops::Range;

use super::material::SpringParams;

/// Largest stiffness a spring may have, as in PhysTwin.
pub const MAX_STIFFNESS: f32 = 1.0e5;

/// The springs of a body, as structure-of-arrays. Spring `s` joins particles
/// `a[s]` and `b[s]` (with `a[s] < b[s]`); stiffness is kept as log Y and used
/// as `clamp(exp(log Y), 0, 1e5)`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Springs {
    /// First particle of each spring.
    pub a: Vec<u32>,
    /// Second particle of each spring.
    pub b: Vec<u32>,
    /// Rest length of each spring (metres).
    pub rest_length: Vec<f32>,
    /// Natural log of each spring's stiffness Y.
    pub log_stiffness: Vec<f32>,
}

impl Springs {
    /// Number of springs.
    pub fn len(&self) -> usize {
        self.a.len()
    }

    /// Whether there are no springs.
    pub fn is_empty(&self) -> bool {
        self.a.is_empty()
    }

    /// The stiffness Y of every spring, clamped to [0, 1e5].
    pub fn stiffness(&self) -> Vec<f32> {
        self.log_stiffness
            .iter()
            .map(|l| l.exp().clamp(0.0, MAX_STIFFNESS))
            .collect()
    }
}

/// Pairs of particles to join: for every particle, its nearest
/// `max_neighbours` (itself included) within `radius`; each pair once, as
/// (smaller, larger) index, sorted; pairs closer than `min_rest_length` left out.
pub fn neighbour_pairs(rest: &[Vec3], params: &SpringParams) -> Vec<[u32; 2]> {
    let Some(max_n) = NonZeroUsize::new(params.max_neighbours) else {
        return Vec::new();
    };
    let points: Vec<[f32; 3]> = rest.iter().map(|p| p.to_array()).collect();
    let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(&points) else {
        return Vec::new();
    };
    let radius_sq = params.radius * params.radius;
    let min_sq = params.min_rest_length * params.min_rest_length;
    let mut pairs = Vec::with_capacity(rest.len() * params.max_neighbours / 2);
    for (i, p) in points.iter().enumerate() {
        let found = tree
            .query(p)
            .nearest_n::<SquaredEuclidean<f32>>(max_n)
            .within(radius_sq)
            .execute();
        for hit in found {
            let j = hit.item as usize;
            if j != i && hit.distance > min_sq {
                pairs.push([i.min(j) as u32, i.max(j) as u32]);
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// For every particle, the springs that touch it, in a fixed order, so that
/// forces can be gathered per particle without races and with the same
/// summation order on any number of threads. Springs are sorted by their
/// first end, so a particle's first-end springs are one contiguous range of
/// the spring arrays. Each spring also has a slot in an array ordered by
/// second end, where a particle's second-end springs are contiguous too: a
/// force written to its spring's slot is gathered by a sequential read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Incidence {
    /// `first[i]..first[i + 1]` are the springs whose first end is particle `i`.
    pub first: Vec<u32>,
    /// `second[i]..second[i + 1]` are the slots of the springs whose second end is particle `i`.
    pub second: Vec<u32>,
    /// The slot of each spring in second-end order.
    pub second_slot: Vec<u32>,
    /// The spring of each slot (the inverse of `second_slot`).
    pub by_second: Vec<u32>,
}

/// Prefix sums of per-particle counts: offsets of `n` consecutive ranges.
fn offsets(n: usize, ends: &[u32]) -> Vec<u32> {
    let mut offsets = vec![0u32; n + 1];
    for &e in ends {
        offsets[e as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    offsets
}

impl Incidence {
    /// Builds the incidence lists of `springs` (sorted by first end) over `n` particles.
    pub fn new(n: usize, springs: &Springs) -> Self {
        debug_assert!(springs.a.is_sorted(), "springs must be sorted by first end");
        let first = offsets(n, &springs.a);
        let second = offsets(n, &springs.b);
        let mut cursor = second.clone();
        let second_slot = springs
            .b
            .iter()
            .map(|&b| {
                cursor[b as usize] += 1;
                cursor[b as usize] - 1
            })
            .collect::<Vec<u32>>();
        let mut by_second = vec![0u32; second_slot.len()];
        for (spring, &slot) in second_slot.iter().enumerate() {
            by_second[slot as usize] = spring as u32;
        }
        Self {
            first,
            second,
            second_slot,
            by_second,
        }
    }

    /// The springs whose first end is particle `i`.
    #[inline]
    pub fn first_end(&self, i: usize) -> Range<usize> {
        self.first[i] as usize..self.first[i + 1] as usize
    }

    /// The slots (see [`Incidence::second_slot`]) of the springs whose second end is particle `i`.
    #[inline]
    pub fn second_end(&self, i: usize) -> Range<usize> {
        self.second[i] as usize..self.second[i + 1] as usize
    }

    /// The largest number of springs at one particle.
    pub fn max_degree(&self) -> usize {
        (0..self.first.len() - 1)
            .map(|i| self.first_end(i).len() + self.second_end(i).len())
            .max()
            .unwrap_or(0)
    }
}

/// One spring as the position-based solver reads it, packed in 16 bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct PackedSpring {
    /// First particle.
    pub a: u32,
    /// Second particle.
    pub b: u32,
    /// Rest length (metres).
    pub rest_length: f32,
    /// Compliance times h^2: rest length over stiffness (m/N); infinite for Y = 0.
    pub compliance: f32,
}

/// Springs grouped so that no two springs of a group share a particle: a
/// group can be projected in parallel with no races and a result that does
/// not depend on the order, hence not on the thread count. Springs are
/// stored packed, group after group, in ascending spring order within a group.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SpringColouring {
    /// The springs, group after group.
    pub springs: Vec<PackedSpring>,
    /// `ranges[g]..ranges[g + 1]` is group `g`'s slice of `springs`.
    pub ranges: Vec<u32>,
}

impl SpringColouring {
    /// Greedy colouring in spring order: each spring takes the lowest colour
    /// that neither of its particles has used yet.
    pub fn new(n: usize, springs: &Springs, stiffness: &[f32], max_degree: usize) -> Self {
        let words = (2 * max_degree).div_ceil(64).max(1);
        let mut used = vec![0u64; n * words];
        let mut colour_of = Vec::with_capacity(springs.len());
        let mut colours = 0usize;
        for (&a, &b) in springs.a.iter().zip(&springs.b) {
            let (a, b) = (a as usize * words, b as usize * words);
            let mut c = 0;
            for w in 0..words {
                let free = !(used[a + w] | used[b + w]);
                if free != 0 {
                    c = w * 64 + free.trailing_zeros() as usize;
                    break;
                }
            }
            used[a + c / 64] |= 1 << (c % 64);
            used[b + c / 64] |= 1 << (c % 64);
            colour_of.push(c as u32);
            colours = colours.max(c + 1);
        }
        let mut ranges = vec![0u32; colours + 1];
        for &c in &colour_of {
            ranges[c as usize + 1] += 1;
        }
        for c in 0..colours {
            ranges[c + 1] += ranges[c];
        }
        let mut cursor = ranges.clone();
        let mut packed = vec![PackedSpring::default(); springs.len()];
        for (s, &c) in colour_of.iter().enumerate() {
            let rest_length = springs.rest_length[s];
            packed[cursor[c as usize] as usize] = PackedSpring {
                a: springs.a[s],
                b: springs.b[s],
                rest_length,
                compliance: rest_length / stiffness[s],
            };
            cursor[c as usize] += 1;
        }
        Self {
            springs: packed,
            ranges,
        }
    }

    /// Number of groups.
    pub fn groups(&self) -> usize {
        self.ranges.len().saturating_sub(1)
    }

    /// The springs of group `g`.
    pub fn group(&self, g: usize) -> &[PackedSpring] {
        &self.springs[self.ranges[g] as usize..self.ranges[g + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize) -> Springs {
        let a: Vec<u32> = (0..n as u32 - 1).collect();
        let b: Vec<u32> = (1..n as u32).collect();
        Springs {
            rest_length: vec![1.0; n - 1],
            log_stiffness: vec![0.0; n - 1],
            a,
            b,
        }
    }

    #[test]
    fn colour_groups_share_no_particle() {
        let springs = line(10);
        let inc = Incidence::new(10, &springs);
        let colouring = SpringColouring::new(10, &springs, &springs.stiffness(), inc.max_degree());
        assert_eq!(colouring.groups(), 2);
        for g in 0..colouring.groups() {
            let mut touched: Vec<u32> =
                colouring.group(g).iter().flat_map(|s| [s.a, s.b]).collect();
            let n = touched.len();
            touched.sort_unstable();
            touched.dedup();
            assert_eq!(touched.len(), n);
        }
    }

    #[test]
    fn incidence_lists_every_spring_once_per_end() {
        let springs = line(5);
        let inc = Incidence::new(5, &springs);
        assert_eq!((inc.first_end(0), inc.second_end(0)), (0..1, 0..0));
        assert_eq!((inc.first_end(2), inc.second_end(2)), (2..3, 1..2));
        assert_eq!((inc.first_end(4), inc.second_end(4)), (4..4, 3..4));
        // Spring s (s -> s + 1) is the only second-end spring of particle s + 1.
        assert_eq!(inc.second_slot, vec![0, 1, 2, 3]);
        assert_eq!(inc.max_degree(), 2);
    }

    #[test]
    fn neighbour_pairs_respect_radius_and_count() {
        let rest: Vec<Vec3> = (0..20)
            .map(|i| Vec3::new(i as f32 * 0.01, 0.0, 0.0))
            .collect();
        let params = SpringParams {
            radius: 0.025,
            max_neighbours: 30,
            ..SpringParams::default()
        };
        let pairs = neighbour_pairs(&rest, &params);
        // Each particle reaches two on either side: 19 + 18 pairs.
        assert_eq!(pairs.len(), 37);
        let few = SpringParams {
            max_neighbours: 3,
            ..params
        };
        // Self and the two nearest: both sides inside, and at each end one more two apart.
        assert_eq!(neighbour_pairs(&rest, &few).len(), 21);
    }
}
