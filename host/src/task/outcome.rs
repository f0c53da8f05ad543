//! A task's success criterion applied to an episode: every rule of the
//! task judged, the task's deciding rule named, and the figures each rule
//! measured.

use glam::Vec3;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt;

use super::cloth_folding::{ClothFoldingResult, ClothRule};
use super::rope_routing::{RopeRoutingResult, RopeRule};
use super::spec::Success;
use super::toy_packing::{ToyPackingResult, ToyRule};
use crate::sim::body::Body;

/// What one rule measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Figures {
    /// Rope routing figures.
    RopeRouting(RopeRoutingResult),
    /// Toy packing figures.
    ToyPacking(ToyPackingResult),
    /// Cloth folding figures.
    ClothFolding(ClothFoldingResult),
}

impl Figures {
    /// Whether the rule passed the episode.
    pub fn success(&self) -> bool {
        match self {
            Figures::RopeRouting(r) => r.success,
            Figures::ToyPacking(r) => r.success,
            Figures::ClothFolding(r) => r.success,
        }
    }
}

impl fmt::Display for Figures {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Figures::RopeRouting(r) => write!(
                f,
                "routed frames: {} of the last {} (needed {}); crossings per plane needed: {}",
                r.routed_frames, r.checked_frames, r.min_routed, r.threshold
            ),
            Figures::ToyPacking(r) => write!(
                f,
                "particles inside the container: {} ({:.3} of all, needed {:.3})",
                r.inside, r.fraction, r.min_fraction
            ),
            Figures::ClothFolding(r) => write!(
                f,
                "corners: {}; IoU with the enclosing triangle: {:.3} (needed {:.3}); area ratio: {:.3} (needed {:.3})",
                r.corners, r.iou, r.min_iou, r.area_ratio, r.min_area_ratio
            ),
        }
    }
}

/// What a task's criterion measured on an episode, under every rule.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Outcome {
    /// The criterion (`rope_routing`, `toy_packing`, `cloth_folding`).
    pub kind: &'static str,
    /// The rule that decides `success`.
    pub rule: &'static str,
    /// The deciding rule's verdict (false for an episode without frames).
    pub success: bool,
    /// Every rule's verdict, by name.
    pub success_by_rule: BTreeMap<&'static str, bool>,
    /// Every rule's figures, by name (empty for an episode without frames).
    pub rules: BTreeMap<&'static str, Figures>,
}

impl Outcome {
    /// Whether the episode succeeded under the deciding rule.
    pub fn success(&self) -> bool {
        self.success
    }

    fn new(kind: &'static str, rule: &'static str, rules: Vec<(&'static str, Figures)>) -> Self {
        let success_by_rule = rules.iter().map(|(n, f)| (*n, f.success())).collect();
        let rules: BTreeMap<&'static str, Figures> = rules.into_iter().collect();
        Self {
            kind,
            rule,
            success: rules.get(rule).is_some_and(Figures::success),
            success_by_rule,
            rules,
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Some(deciding) = self.rules.get(self.rule) else {
            return write!(f, "no frames to judge");
        };
        write!(f, "{deciding} (rule `{}`)", self.rule)?;
        let others: Vec<String> = self
            .success_by_rule
            .iter()
            .filter(|(name, _)| **name != self.rule)
            .map(|(name, ok)| format!("{name} {}", if *ok { "pass" } else { "fail" }))
            .collect();
        if !others.is_empty() {
            write!(f, "; other rules: {}", others.join(", "))?;
        }
        Ok(())
    }
}

impl Success {
    /// Judges an episode of `body` from its positions per frame (storage
    /// order) under every rule of the task.
    pub fn evaluate(&self, body: &Body, history: &[Vec<Vec3>]) -> Outcome {
        let (kind, rule) = match self {
            Success::RopeRouting(r) => ("rope_routing", r.rule.name()),
            Success::ToyPacking(t) => ("toy_packing", t.rule.name()),
            Success::ClothFolding(c) => ("cloth_folding", c.rule.name()),
        };
        let Some(last) = history.last() else {
            return Outcome::new(kind, rule, Vec::new());
        };
        let rules = match self {
            Success::RopeRouting(rope) => RopeRule::ALL
                .iter()
                .map(|r| {
                    let figures = rope.evaluate(*r, body.springs(), body.rest(), history);
                    (r.name(), Figures::RopeRouting(figures))
                })
                .collect(),
            Success::ToyPacking(toy) => ToyRule::ALL
                .iter()
                .map(|r| (r.name(), Figures::ToyPacking(toy.evaluate(*r, last))))
                .collect(),
            Success::ClothFolding(cloth) => ClothRule::ALL
                .iter()
                .map(|r| (r.name(), Figures::ClothFolding(cloth.evaluate(*r, last))))
                .collect(),
        };
        Outcome::new(kind, rule, rules)
    }

    /// Makes the released code's rule decide: the rope's synthesis filter
    /// (for generating) or its evaluation rule (for `evaluation`), the
    /// toy's and the cloth's released rules.
    pub fn decide_by_released_rules(&mut self, evaluation: bool) {
        match self {
            Success::RopeRouting(rope) => {
                rope.rule = if evaluation {
                    RopeRule::ReleasedEval
                } else {
                    RopeRule::ReleasedFilter
                }
            }
            Success::ToyPacking(toy) => toy.rule = ToyRule::Released,
            Success::ClothFolding(cloth) => cloth.rule = ClothRule::Released,
        }
    }
}

/// The success rate of every rule over episodes' recorded outcomes (the
/// JSON an [`Outcome`] serialises to): for each rule named by any of
/// them, the fraction of all the episodes it passed. An episode whose
/// outcome has no verdicts (cut short, failed to run) fails every rule.
pub fn rates_by_rule<'a>(
    outcomes: impl IntoIterator<Item = &'a serde_json::Value>,
) -> BTreeMap<String, f64> {
    let mut passed: BTreeMap<String, usize> = BTreeMap::new();
    let mut episodes = 0usize;
    for outcome in outcomes {
        episodes += 1;
        let Some(verdicts) = outcome.get("success_by_rule").and_then(|v| v.as_object()) else {
            continue;
        };
        for (rule, ok) in verdicts {
            *passed.entry(rule.clone()).or_default() += usize::from(ok.as_bool() == Some(true));
        }
    }
    passed
        .into_iter()
        .map(|(rule, n)| (rule, n as f64 / episodes.max(1) as f64))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_count_every_episode_and_missing_verdicts_as_failures() {
        let outcomes = [
            serde_json::json!({"success_by_rule": {"ours": true, "released": false}}),
            serde_json::json!({"success_by_rule": {"ours": true, "released": true}}),
            serde_json::json!({"kind": "failed", "reason": "diverged"}),
            serde_json::Value::Null,
        ];
        let rates = rates_by_rule(&outcomes);
        assert_eq!(rates.len(), 2);
        assert_eq!(rates["ours"], 0.5);
        assert_eq!(rates["released"], 0.25);
    }
}
