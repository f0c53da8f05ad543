//! Toy packing success (pipeline.md): enough object particles inside the
//! container's minimal oriented bounding box, scaled by 1.05, at the final
//! frame.
//!
//! The paper's count (3050 particles) belongs to its toy's resolution; ours
//! is the fraction `min_fraction` of the toy's particles, stated in the task.

use glam::Vec3;

pub use crate::sim::fixture::OrientedBox;
use serde::{Deserialize, Serialize};

/// The toy packing criterion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToyPacking {
    /// The container's minimal oriented bounding box.
    pub container: OrientedBox,
    /// The box is scaled by this about its centre (paper: 1.05).
    pub scale: f32,
    /// Fraction of the toy's particles that must be inside.
    pub min_fraction: f32,
}

/// What the toy criterion measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ToyPackingResult {
    /// Particles inside the scaled box at the final frame.
    pub inside: usize,
    /// Their fraction of all particles.
    pub fraction: f32,
    /// The fraction needed.
    pub min_fraction: f32,
    /// Whether the episode succeeded.
    pub success: bool,
}

impl ToyPacking {
    /// Evaluates the final frame `x`.
    pub fn evaluate(&self, x: &[Vec3]) -> ToyPackingResult {
        let inside = x
            .iter()
            .filter(|p| self.container.contains(**p, self.scale))
            .count();
        let fraction = inside as f32 / x.len().max(1) as f32;
        ToyPackingResult {
            inside,
            fraction,
            min_fraction: self.min_fraction,
            success: !x.is_empty() && fraction >= self.min_fraction,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::shape::{Placement, ShapeSpec};

    fn toy_at(x: f32, y: f32, z: f32) -> Vec<Vec3> {
        let placement = Placement {
            position: [x, y, z],
            ..Placement::default()
        };
        ShapeSpec::Toy {
            size: 0.2,
            spacing: 0.01,
        }
        .sample(&placement)
        .unwrap()
    }

    #[test]
    fn inside_succeeds_outside_and_half_in_fail() {
        // The paper's box: a 27 x 20 cm footprint, 13 cm deep, at (0.45, 0.18, 0).
        let criterion = ToyPacking {
            container: OrientedBox {
                centre: [0.45, 0.18, 0.065],
                half_extents: [0.135, 0.10, 0.065],
                yaw_deg: 0.0,
            },
            scale: 1.05,
            min_fraction: 0.9,
        };
        // The toy is 28 cm long, its head towards +x: centred in the box, its origin sits 2 cm back.
        let inside = criterion.evaluate(&toy_at(0.43, 0.18, 0.0));
        // The head (15 cm up) rises a little over the 13 cm walls.
        assert!(inside.success && inside.fraction > 0.98, "{inside:?}");
        let outside = criterion.evaluate(&toy_at(0.50, -0.17, 0.0));
        assert!(!outside.success && outside.inside == 0, "{outside:?}");
        // Half in: straddling the box's +x wall.
        let half = criterion.evaluate(&toy_at(0.45 + 0.135, 0.18, 0.0));
        assert!(
            !half.success && half.fraction > 0.2 && half.fraction < 0.8,
            "{half:?}"
        );
        // The 5 % margin counts: just outside the box, inside the scaled one.
        let turned = OrientedBox {
            yaw_deg: 90.0,
            ..criterion.container.clone()
        };
        assert!(turned.contains(Vec3::new(0.45 + 0.102, 0.18, 0.01), 1.05));
        assert!(!turned.contains(Vec3::new(0.45 + 0.102, 0.18, 0.01), 1.0));
    }
}
