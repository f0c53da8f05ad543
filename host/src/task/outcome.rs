//! A task's success criterion applied to an episode: one entry point for
//! the three criteria, and the figures each one measured.

use glam::Vec3;
use serde::Serialize;
use std::fmt;

use super::cloth_folding::ClothFoldingResult;
use super::rope_routing::RopeRoutingResult;
use super::spec::Success;
use super::toy_packing::ToyPackingResult;
use crate::sim::body::Body;

/// What a success criterion measured on an episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// Rope routing figures.
    RopeRouting(RopeRoutingResult),
    /// Toy packing figures.
    ToyPacking(ToyPackingResult),
    /// Cloth folding figures.
    ClothFolding(ClothFoldingResult),
    /// The episode has no frames to judge.
    NoFrames,
}

impl Outcome {
    /// Whether the episode succeeded.
    pub fn success(&self) -> bool {
        match self {
            Outcome::RopeRouting(r) => r.success,
            Outcome::ToyPacking(r) => r.success,
            Outcome::ClothFolding(r) => r.success,
            Outcome::NoFrames => false,
        }
    }
}

impl fmt::Display for Outcome {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Outcome::RopeRouting(r) => write!(
                f,
                "routed frames: {} of the last {} (needed {}); crossings per plane needed: {}",
                r.routed_frames, r.checked_frames, r.min_routed, r.threshold
            ),
            Outcome::ToyPacking(r) => write!(
                f,
                "particles inside the container: {} ({:.3} of all, needed {:.3})",
                r.inside, r.fraction, r.min_fraction
            ),
            Outcome::ClothFolding(r) => write!(
                f,
                "corners: {}; IoU with the enclosing triangle: {:.3} (needed {:.3}); area ratio: {:.3} (needed {:.3})",
                r.corners, r.iou, r.min_iou, r.area_ratio, r.min_area_ratio
            ),
            Outcome::NoFrames => write!(f, "no frames to judge"),
        }
    }
}

impl Success {
    /// Judges an episode of `body` from its positions per frame (storage order).
    pub fn evaluate(&self, body: &Body, history: &[Vec<Vec3>]) -> Outcome {
        let Some(last) = history.last() else {
            return Outcome::NoFrames;
        };
        match self {
            Success::RopeRouting(rope) => {
                Outcome::RopeRouting(rope.evaluate(body.springs(), body.rest(), history))
            }
            Success::ToyPacking(toy) => Outcome::ToyPacking(toy.evaluate(last)),
            Success::ClothFolding(cloth) => Outcome::ClothFolding(cloth.evaluate(last)),
        }
    }
}
