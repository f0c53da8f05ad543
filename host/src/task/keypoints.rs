//! Object keypoints: K particles chosen once per task by farthest-point
//! sampling on the rest shape, whose positions each frame are the policy's
//! privileged view of the object (`observation.environment_state`).

use glam::Vec3;
use serde::Serialize;

use crate::sim::body::{Body, ParticleState};

/// Keypoints a task has unless its file says otherwise.
pub const DEFAULT_KEYPOINTS: usize = 32;

/// The keypoints of a task's object.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub struct Keypoints {
    /// Particle indices in the object's own order (its particle file's),
    /// in the order they were chosen.
    pub indices: Vec<u32>,
    /// For each keypoint, its particle's place in the body's storage order.
    #[serde(skip)]
    storage: Vec<usize>,
}

impl Keypoints {
    /// `k` keypoints of `body` by farthest-point sampling on its rest shape:
    /// first the particle farthest from the centroid, then each time the
    /// particle farthest from those chosen (ties to the lowest index), so
    /// the same object gives the same indices on every run. `k` is at most
    /// the particle count.
    pub fn farthest_point(body: &Body, k: usize) -> Self {
        let rest = body.positions_in_original_order(&body.rest_state());
        let indices = farthest_point_sample(&rest, k.min(rest.len()));
        let storage_of = body.slots_by_original();
        let storage = indices.iter().map(|&i| storage_of[i as usize]).collect();
        Self { indices, storage }
    }

    /// Keypoints chosen.
    pub fn len(&self) -> usize {
        self.indices.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Components of [`Keypoints::positions`]: 3 per keypoint.
    pub fn dim(&self) -> usize {
        3 * self.len()
    }

    /// The keypoints' positions in `state` (world frame, which is the robot
    /// base frame), x, y, z of each in turn.
    pub fn positions(&self, state: &ParticleState) -> Vec<f32> {
        self.storage
            .iter()
            .flat_map(|&i| state.x[i].to_array())
            .collect()
    }
}

/// Feature names of the positions of the keypoints `indices`:
/// `p<index>.x`, `p<index>.y`, `p<index>.z` of each in turn.
pub fn feature_names(indices: &[u32]) -> Vec<String> {
    indices
        .iter()
        .flat_map(|i| ["x", "y", "z"].map(|c| format!("p{i}.{c}")))
        .collect()
}

/// Greedy farthest-point sampling of `k` of `points`.
fn farthest_point_sample(points: &[Vec3], k: usize) -> Vec<u32> {
    if points.is_empty() || k == 0 {
        return Vec::new();
    }
    let centroid = points.iter().copied().sum::<Vec3>() / points.len() as f32;
    let farthest = |distance: &[f32]| {
        distance
            .iter()
            .enumerate()
            .fold(
                (0, f32::MIN),
                |best, (i, &d)| {
                    if d > best.1 { (i, d) } else { best }
                },
            )
            .0
    };
    let from_centroid: Vec<f32> = points.iter().map(|p| p.distance(centroid)).collect();
    let mut chosen = vec![farthest(&from_centroid)];
    let mut nearest: Vec<f32> = points
        .iter()
        .map(|p| p.distance(points[chosen[0]]))
        .collect();
    while chosen.len() < k {
        let next = farthest(&nearest);
        chosen.push(next);
        for (d, p) in nearest.iter_mut().zip(points) {
            *d = d.min(p.distance(points[next]));
        }
    }
    chosen.into_iter().map(|i| i as u32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_spread_over_the_shape_and_never_repeat() {
        // A 10 x 10 grid: the first pick is a corner, the next the opposite corner.
        let points: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new((i % 10) as f32, (i / 10) as f32, 0.0))
            .collect();
        let picked = farthest_point_sample(&points, 4);
        assert_eq!(picked[..2], [0, 99]);
        let mut sorted = picked.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), 4);
        // The four corners are the four farthest-spread points.
        assert_eq!(sorted, vec![0, 9, 90, 99]);
        assert_eq!(farthest_point_sample(&points, 0), Vec::<u32>::new());
    }
}
