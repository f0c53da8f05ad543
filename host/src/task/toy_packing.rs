//! Toy packing success (pipeline.md): enough object particles inside the
//! container's minimal oriented bounding box, scaled by 1.05, at the final
//! frame.
//!
//! The paper's count (3050 particles) belongs to its toy's resolution; ours
//! is the fraction `min_fraction` of the toy's particles, stated in the task.
//!
//! Two rules, both judged on every episode ([`ToyRule`]): ours (the
//! container fixture's own box) and the released one (the minimal oriented
//! bounding box of the container mesh's vertices, as Open3D's robust
//! minimal box gives it, with its own count fraction).

use glam::Vec3;

pub use crate::sim::fixture::OrientedBox;
use serde::{Deserialize, Serialize};

/// One way of judging a toy episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ToyRule {
    /// The container fixture's box, `min_fraction` of the particles.
    #[default]
    Ours,
    /// The minimal box of the container mesh's vertices, `released_min_fraction` of the particles.
    Released,
}

impl ToyRule {
    /// Every toy rule.
    pub const ALL: [ToyRule; 2] = [ToyRule::Ours, ToyRule::Released];

    /// The rule's name in task files and results.
    pub fn name(self) -> &'static str {
        match self {
            ToyRule::Ours => "ours",
            ToyRule::Released => "released",
        }
    }
}

/// The toy packing criterion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToyPacking {
    /// The rule that decides an episode's success (both are recorded).
    pub rule: ToyRule,
    /// The container's oriented bounding box.
    pub container: OrientedBox,
    /// The minimal oriented bounding box of the container mesh's vertices.
    pub released_box: OrientedBox,
    /// The fraction of the particles the released rule needs inside.
    pub released_min_fraction: f32,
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
    /// Evaluates the final frame `x` under `rule`.
    pub fn evaluate(&self, rule: ToyRule, x: &[Vec3]) -> ToyPackingResult {
        let (container, min_fraction) = match rule {
            ToyRule::Ours => (&self.container, self.min_fraction),
            ToyRule::Released => (&self.released_box, self.released_min_fraction),
        };
        let inside = x
            .iter()
            .filter(|p| container.contains(**p, self.scale))
            .count();
        let fraction = inside as f32 / x.len().max(1) as f32;
        ToyPackingResult {
            inside,
            fraction,
            min_fraction,
            success: !x.is_empty() && fraction >= min_fraction,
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
        let container = OrientedBox {
            centre: [0.45, 0.18, 0.065],
            half_extents: [0.135, 0.10, 0.065],
            yaw_deg: 0.0,
        };
        let criterion = ToyPacking {
            rule: ToyRule::Ours,
            released_box: container.clone(),
            container,
            released_min_fraction: 0.5,
            scale: 1.05,
            min_fraction: 0.9,
        };
        let evaluate = |x: &[Vec3]| criterion.evaluate(ToyRule::Ours, x);
        // The toy is 28 cm long, its head towards +x: centred in the box, its origin sits 2 cm back.
        let inside = evaluate(&toy_at(0.43, 0.18, 0.0));
        // The head (15 cm up) rises a little over the 13 cm walls.
        assert!(inside.success && inside.fraction > 0.98, "{inside:?}");
        let outside = evaluate(&toy_at(0.50, -0.17, 0.0));
        assert!(!outside.success && outside.inside == 0, "{outside:?}");
        // Half in: straddling the box's +x wall.
        let half = evaluate(&toy_at(0.45 + 0.135, 0.18, 0.0));
        assert!(
            !half.success && half.fraction > 0.2 && half.fraction < 0.8,
            "{half:?}"
        );
        // The released rule's fraction (0.5 here) lets the half-in toy pass.
        let released = criterion.evaluate(ToyRule::Released, &toy_at(0.45 + 0.135, 0.18, 0.0));
        assert_eq!(released.fraction, half.fraction);
        assert_eq!(released.success, half.fraction >= 0.5);
        // The 5 % margin counts: just outside the box, inside the scaled one.
        let turned = OrientedBox {
            yaw_deg: 90.0,
            ..criterion.container.clone()
        };
        assert!(turned.contains(Vec3::new(0.45 + 0.102, 0.18, 0.01), 1.05));
        assert!(!turned.contains(Vec3::new(0.45 + 0.102, 0.18, 0.01), 1.0));
    }

    #[test]
    fn the_minimal_box_of_the_container_mesh_is_its_outer_box_turned_with_it() {
        let mut container = crate::sim::fixture::FixtureSpec::paper_container();
        container.yaw_deg = 30.0;
        let around = OrientedBox::around(&container.vertices()).unwrap();
        let outer = container.bounding_box();
        let centre = Vec3::from(around.centre) - Vec3::from(outer.centre);
        assert!(centre.length() < 1e-5, "{around:?} {outer:?}");
        // The same box, whichever of its sides the search calls x.
        let mut a = around.half_extents;
        let mut b = outer.half_extents;
        a[..2].sort_by(f32::total_cmp);
        b[..2].sort_by(f32::total_cmp);
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-5, "{around:?} {outer:?}");
        }
        let turn = (around.yaw_deg - 30.0).rem_euclid(90.0);
        assert!(!(1e-3..=90.0 - 1e-3).contains(&turn), "{}", around.yaw_deg);
    }
}
