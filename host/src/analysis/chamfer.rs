//! Chamfer distance between two point sets, and the size of a point set.

use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

use crate::sim::spatial_sort::bounds;

/// Mean distance from each point of `from` to its nearest point of `to`.
fn mean_nearest(from: &[Vec3], to: &[Vec3]) -> f32 {
    let points: Vec<[f32; 3]> = to.iter().map(|p| p.to_array()).collect();
    let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(&points) else {
        return f32::INFINITY;
    };
    let total: f64 = from
        .iter()
        .map(|p| {
            tree.query(&p.to_array())
                .nearest_one::<SquaredEuclidean<f32>>()
                .execute()
                .distance
                .sqrt() as f64
        })
        .sum();
    (total / from.len().max(1) as f64) as f32
}

/// Symmetric Chamfer distance: the mean of the two directed mean
/// nearest-neighbour distances (metres). Infinite when either set is empty.
pub fn chamfer_distance(a: &[Vec3], b: &[Vec3]) -> f32 {
    if a.is_empty() || b.is_empty() {
        return f32::INFINITY;
    }
    0.5 * (mean_nearest(a, b) + mean_nearest(b, a))
}

/// Diagonal of the axis-aligned bounding box of `points` (metres).
pub fn extent(points: &[Vec3]) -> f32 {
    let (lo, hi) = bounds(points);
    if points.is_empty() {
        0.0
    } else {
        (hi - lo).length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chamfer_of_a_shifted_grid_is_the_shift() {
        let a: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new((i % 10) as f32, (i / 10) as f32, 0.0))
            .collect();
        let b: Vec<Vec3> = a.iter().map(|p| *p + Vec3::Z * 0.1).collect();
        assert!((chamfer_distance(&a, &b) - 0.1).abs() < 1e-5);
        assert_eq!(chamfer_distance(&a, &a), 0.0);
        assert!((extent(&a) - (81.0f32 * 2.0).sqrt()).abs() < 1e-4);
    }
}
