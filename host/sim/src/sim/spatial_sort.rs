//! Spatial ordering of particles along a Morton (Z-order) curve, so that
//! neighbours in space are neighbours in memory and spring loops stay in cache.

use glam::Vec3;

/// Bits per axis of the Morton code (3 x 21 = 63 bits).
const BITS: u32 = 21;

/// Spreads the low 21 bits of `v` so that two zero bits follow each bit.
fn spread_bits(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | (x << 32)) & 0x1f00000000ffff;
    x = (x | (x << 16)) & 0x1f0000ff0000ff;
    x = (x | (x << 8)) & 0x100f00f00f00f00f;
    x = (x | (x << 4)) & 0x10c30c30c30c30c3;
    x = (x | (x << 2)) & 0x1249249249249249;
    x
}

/// The low and high corners of the axis-aligned box around `points`
/// (`f32::MAX` and `f32::MIN` in every axis when there are none).
pub fn bounds(points: &[Vec3]) -> (Vec3, Vec3) {
    points.iter().fold(
        (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    )
}

/// The order in which to store `points`: `order[k]` is the index of the point
/// that goes to slot `k`. Ties keep their input order, so the result is
/// deterministic.
pub fn morton_order(points: &[Vec3]) -> Vec<u32> {
    let (lo, hi) = bounds(points);
    let extent = (hi - lo).max_element().max(f32::MIN_POSITIVE);
    let scale = ((1u64 << BITS) - 1) as f32 / extent;
    let code = |p: &Vec3| {
        let q = ((*p - lo) * scale).max(Vec3::ZERO);
        spread_bits(q.x as u64) | (spread_bits(q.y as u64) << 1) | (spread_bits(q.z as u64) << 2)
    };
    let mut keyed: Vec<(u64, u32)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (code(p), i as u32))
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_is_a_permutation_that_groups_neighbours() {
        let points: Vec<Vec3> = (0..64)
            .map(|i| Vec3::new((i % 8) as f32, (i / 8) as f32, 0.0))
            .collect();
        let order = morton_order(&points);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..64).collect::<Vec<u32>>());
        // The first four slots of a Z-order curve are one 2 x 2 block.
        let block: Vec<Vec3> = order[..4].iter().map(|&i| points[i as usize]).collect();
        assert!(block.iter().all(|p| p.x <= 1.0 && p.y <= 1.0), "{block:?}");
    }
}
