//! Rope routing success (pipeline.md): spring segments crossing both planes
//! y = y_min and y = y_max of the clip box, inside its xz rectangle, in
//! enough of the last frames.
//!
//! Four rules, every one judged on every episode ([`RopeRule`]): ours (the
//! box turned with the clip, 30 of the last 100 frames), the paper's (the
//! box along the world axes, 30 of the last 100), the released evaluation's
//! (world axes, the last frame only) and the released synthesis filter's (the
//! clip's groove in the clip frame, 30 % of the last 54 frames).
//!
//! The paper's count threshold (100 crossings per plane) belongs to its
//! particle resolution. Ours is stated relative to the rope itself: a plane
//! cut square across the rope at rest is crossed by `section` springs, and a
//! frame is routed when each clip plane is crossed by at least
//! `section_fraction` of that many.

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::sim::spatial_sort::bounds;
use crate::sim::springs::Springs;

/// The clip's check box: a box on the table, turned about z.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipBox {
    /// Centre of its footprint on the table (metres); the box spans z from `centre[2]` up.
    pub centre: [f32; 3],
    /// Extent along its own x, y and z (metres).
    pub size: [f32; 3],
    /// Turn about z (degrees).
    pub yaw_deg: f32,
}

impl ClipBox {
    /// The paper's box: 3.5 x 3.5 cm, 3 cm tall, at (0.62, 0.05, 0), turned -2 degrees.
    pub fn paper() -> Self {
        Self {
            centre: [0.62, 0.05, 0.0],
            size: [0.035, 0.035, 0.03],
            yaw_deg: -2.0,
        }
    }

    /// `p` in the box frame: origin at the footprint centre, axes turned with the box.
    fn local(&self, p: Vec3) -> Vec3 {
        Quat::from_rotation_z(-self.yaw_deg.to_radians()) * (p - Vec3::from(self.centre))
    }

    /// Spring segments of `x` crossing the planes y = -size_y/2 and y = +size_y/2
    /// of the box frame at a point inside the box's xz rectangle.
    pub fn crossings(&self, springs: &Springs, x: &[Vec3]) -> [usize; 2] {
        let [sx, sy, sz] = self.size;
        let local: Vec<Vec3> = x.iter().map(|p| self.local(*p)).collect();
        let mut counts = [0usize; 2];
        for (plane, count) in [-0.5 * sy, 0.5 * sy].into_iter().zip(&mut counts) {
            for (&a, &b) in springs.a.iter().zip(&springs.b) {
                let (p, q) = (local[a as usize], local[b as usize]);
                if (p.y - plane) * (q.y - plane) >= 0.0 {
                    continue;
                }
                let hit = p + (q - p) * ((plane - p.y) / (q.y - p.y));
                if hit.x.abs() <= 0.5 * sx && (0.0..=sz).contains(&hit.z) {
                    *count += 1;
                }
            }
        }
        counts
    }
}

/// One way of judging a rope episode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RopeRule {
    /// The box turned with the clip; `min_routed` of the last `window` frames.
    #[default]
    Ours,
    /// The paper's: the box along the world axes; 30 of the last 100 frames.
    Paper,
    /// The released evaluation's: the box along the world axes, the last frame only.
    ReleasedEval,
    /// The released synthesis filter's: the groove in the clip frame, 30 % of the last 54 frames.
    ReleasedFilter,
}

impl RopeRule {
    /// Every rope rule.
    pub const ALL: [RopeRule; 4] = [
        RopeRule::Ours,
        RopeRule::Paper,
        RopeRule::ReleasedEval,
        RopeRule::ReleasedFilter,
    ];

    /// The rule's name in task files and results.
    pub fn name(self) -> &'static str {
        match self {
            RopeRule::Ours => "ours",
            RopeRule::Paper => "paper",
            RopeRule::ReleasedEval => "released-eval",
            RopeRule::ReleasedFilter => "released-filter",
        }
    }
}

/// The rope routing criterion.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RopeRouting {
    /// The rule that decides an episode's success (all are recorded).
    #[serde(default)]
    pub rule: RopeRule,
    /// The clip's check box.
    pub clip: ClipBox,
    /// A plane counts when crossed by this fraction of the rope's rest cross-section springs.
    pub section_fraction: f32,
    /// Frames at the end of the episode that are checked (paper: 100).
    pub window: usize,
    /// Routed frames needed among them (paper: 30).
    pub min_routed: usize,
}

/// What the rope criterion measured under one rule.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RopeRoutingResult {
    /// Crossings a plane needs.
    pub threshold: usize,
    /// Routed frames among the checked ones.
    pub routed_frames: usize,
    /// Frames checked.
    pub checked_frames: usize,
    /// Routed frames needed.
    pub min_routed: usize,
    /// Whether the episode succeeded.
    pub success: bool,
}

/// Springs crossing the plane through the rest rope's middle, square to its
/// longest extent: the rope's cross-section count.
pub fn section_springs(springs: &Springs, rest: &[Vec3]) -> usize {
    let (lo, hi) = bounds(rest);
    let axis = (hi - lo).max_position();
    let middle = 0.5 * (lo[axis] + hi[axis]);
    springs
        .a
        .iter()
        .zip(&springs.b)
        .filter(|&(&a, &b)| {
            (rest[a as usize][axis] - middle) * (rest[b as usize][axis] - middle) < 0.0
        })
        .count()
}

impl RopeRouting {
    /// The paper's settings with the stated scaling: half the rope's cross-section.
    pub fn paper() -> Self {
        Self {
            rule: RopeRule::Ours,
            clip: ClipBox::paper(),
            section_fraction: 0.5,
            window: 100,
            min_routed: 30,
        }
    }

    /// The box, the frames checked and the routed frames needed under `rule`.
    fn settings(&self, rule: RopeRule) -> (ClipBox, usize, usize) {
        let world = ClipBox {
            yaw_deg: 0.0,
            ..self.clip.clone()
        };
        match rule {
            RopeRule::Ours => (self.clip.clone(), self.window, self.min_routed),
            RopeRule::Paper => (world, 100, 30),
            RopeRule::ReleasedEval => (world, 1, 1),
            // 30 % of the last 54 frames: 17 frames.
            RopeRule::ReleasedFilter => (self.clip.clone(), 54, (0.3f32 * 54.0).ceil() as usize),
        }
    }

    /// Evaluates an episode under `rule`: `history` holds the positions of every frame.
    /// The crossings a plane needs are the same for every rule (see the module's text).
    pub fn evaluate(
        &self,
        rule: RopeRule,
        springs: &Springs,
        rest: &[Vec3],
        history: &[Vec<Vec3>],
    ) -> RopeRoutingResult {
        let (clip, window, min_routed) = self.settings(rule);
        let threshold = ((self.section_fraction * section_springs(springs, rest) as f32).ceil()
            as usize)
            .max(1);
        let checked = &history[history.len().saturating_sub(window)..];
        let routed_frames = checked
            .iter()
            .filter(|x| clip.crossings(springs, x).iter().all(|&c| c >= threshold))
            .count();
        RopeRoutingResult {
            threshold,
            routed_frames,
            checked_frames: checked.len(),
            min_routed,
            success: routed_frames >= min_routed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::body::Body;
    use crate::sim::material::{Material, SpringParams};
    use crate::sim::shape::{Placement, ShapeSpec};

    /// A 30 cm rope along y, its axis 1.5 cm up, centred at `(x, y)`, turned to run along y.
    fn rope_along_y(x: f32, y: f32) -> (Body, Vec<Vec3>) {
        let shape = ShapeSpec::Rope {
            length: 0.3,
            radius: 0.01,
            spacing: 0.005,
        };
        let placement = Placement {
            position: [x, y, 0.005],
            rotation_deg: [0.0, 0.0, 90.0],
        };
        let points = shape.sample(&placement).unwrap();
        let body =
            Body::from_rest_positions(&points, &SpringParams::default(), Material::default())
                .unwrap();
        let state = body.rest_state();
        (body, state.x)
    }

    fn judge(x: f32, y: f32) -> RopeRoutingResult {
        let (body, at) = rope_along_y(x, y);
        let history = vec![at; 100];
        RopeRouting::paper().evaluate(RopeRule::Ours, body.springs(), body.rest(), &history)
    }

    #[test]
    fn a_threaded_rope_succeeds_and_others_fail() {
        let threaded = judge(0.62, 0.05);
        assert!(threaded.success, "{threaded:?}");
        assert_eq!(threaded.routed_frames, 100);
        // Beside the clip: no crossing at all.
        let beside = judge(0.72, 0.05);
        assert!(!beside.success && beside.routed_frames == 0, "{beside:?}");
        // Half through: the rope ends inside the box, crossing only the near plane.
        let half = judge(0.62, 0.05 - 0.15);
        assert!(!half.success, "{half:?}");
    }

    #[test]
    fn too_few_routed_frames_fail() {
        let (body, through) = rope_along_y(0.62, 0.05);
        let (_, beside) = rope_along_y(0.72, 0.05);
        let criterion = RopeRouting::paper();
        let mut history = vec![beside.clone(); 120];
        for frame in history.iter_mut().skip(120 - 29) {
            *frame = through.clone();
        }
        assert!(
            !criterion
                .evaluate(RopeRule::Ours, body.springs(), body.rest(), &history)
                .success,
            "29 routed frames"
        );
        history[120 - 30] = through;
        assert!(
            criterion
                .evaluate(RopeRule::Ours, body.springs(), body.rest(), &history)
                .success,
            "30 routed frames"
        );
    }

    #[test]
    fn each_rule_has_its_box_and_window() {
        let (body, through) = rope_along_y(0.62, 0.05);
        let (_, beside) = rope_along_y(0.72, 0.05);
        let judge = |rule, history: &[Vec<Vec3>]| {
            RopeRouting::paper().evaluate(rule, body.springs(), body.rest(), history)
        };
        // Routed in the last frame only: the released evaluation passes, the windowed rules fail.
        let mut history = vec![beside.clone(); 100];
        history[99] = through.clone();
        assert!(judge(RopeRule::ReleasedEval, &history).success);
        for rule in [RopeRule::Ours, RopeRule::Paper, RopeRule::ReleasedFilter] {
            assert!(!judge(rule, &history).success, "{rule:?}");
        }
        // 17 routed frames at the end: the filter's 30 % of 54 passes, the 30-of-100 rules fail.
        for frame in history.iter_mut().skip(100 - 17) {
            *frame = through.clone();
        }
        assert!(judge(RopeRule::ReleasedFilter, &history).success);
        assert!(!judge(RopeRule::Paper, &history).success);
        history[100 - 18] = beside.clone();
        history[100 - 17] = beside.clone();
        assert!(
            !judge(RopeRule::ReleasedFilter, &history).success,
            "16 of 54"
        );
        // A rope turned 60 degrees about the clip's centre, through a clip turned with it: the world-axis box and the turned one differ.
        let turn = glam::Quat::from_rotation_z(60f32.to_radians());
        let centre = Vec3::new(0.62, 0.05, 0.0);
        let turned: Vec<Vec3> = through
            .iter()
            .map(|p| turn * (*p - centre) + centre)
            .collect();
        let tilted = RopeRouting {
            clip: ClipBox {
                yaw_deg: 60.0,
                ..ClipBox::paper()
            },
            ..RopeRouting::paper()
        };
        let history = vec![turned; 100];
        let ours = tilted.evaluate(RopeRule::Ours, body.springs(), body.rest(), &history);
        let paper = tilted.evaluate(RopeRule::Paper, body.springs(), body.rest(), &history);
        assert_eq!(ours.routed_frames, 100, "{ours:?}");
        assert_eq!(paper.routed_frames, 0, "{paper:?}");
    }
}
