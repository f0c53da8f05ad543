//! Synthesis presets: named sets of choices for the warp, each a whole
//! method. `default` is ours; `released` is the paper's code as released
//! (pipeline.md, "Audited details of the released code"); `paper` is the
//! paper's text; `yawonly` is the released warp queried at the tool centre
//! point.
//!
//! | choice | default | paper | yawonly | released |
//! |---|---|---|---|---|
//! | Jacobian (field) | affine | the paper's | the paper's | the paper's |
//! | query point | tool centre | tool centre | tool centre | flange |
//! | decay | the task's `decay` | the task's `paper_decay` | the task's `decay` | none |
//! | grasp rotation | the task's restriction | the same | yaw about the tool's z | the same |
//! | manipulation rotation | the task's restriction | the same | full SLERP(R, polar(J R)) | the same |
//! | rotate back to | the warped first manipulation pose | the same | the demo's grasp rotation | the same |
//! | manipulation start | moved to the warped grasp position, fading with the decay | where its warp puts it | the same | the same |
//! | DG* pivot | the particles' centroid | the same | the same | the world origin |
//! | approach | straight down onto the grasp for its last frames (the task's `descent_height`, `descent_frames`) | a straight line from the first pose | the same | the same |
//! | a pose the IK does not reach | refused: the episode fails | the same | the same | taken within 1 cm and 0.4 degrees at the flange, else the arm holds (Real2Sim-Eval) |

use super::approach::Descent;
use crate::robot::controller::IkRule;
use crate::task::spec::{Decay, RotationMode, Warping};

/// The preset, one type with the warp plugins, which read it by name.
pub use deformgen_warp_math::Preset;

/// What a preset decides on the host's side of synthesis.
pub trait HostChoices {
    /// The decay of the manipulation's warp.
    fn decay(self, warping: &Warping) -> Decay;
    /// The rotation restriction of the manipulation's warp.
    fn manipulation_rotation(self, warping: &Warping) -> RotationMode;
    /// Whether the manipulation is moved to start at the warped grasp
    /// position, the offset fading with the decay (ours: the two warps
    /// differ where grasp K and manipulation K do, and the released code
    /// lets the first manipulation frame jump there).
    fn anchors_manipulation_at_grasp(self) -> bool;
    /// Whether the rotate-back phase ends at the demonstration's own grasp
    /// rotation (the released code) rather than the warped manipulation's first.
    fn rotates_back_to_demo(self) -> bool;
    /// The vertical descent that ends the approach (ours: the task's,
    /// unless its height is 0), or none for the straight line from the
    /// first pose (the paper's interpolation, which sweeps the open
    /// fingers through the object when it lies low beside their path).
    fn descent(self, warping: &Warping) -> Option<Descent>;
    /// How the arm answers a warped pose its IK does not reach in the
    /// replay: ours refuses it (the episode fails); the released code takes
    /// near misses and holds at far ones.
    fn ik_rule(self) -> IkRule;
}

impl HostChoices for Preset {
    fn decay(self, warping: &Warping) -> Decay {
        match self {
            Preset::Default | Preset::Yawonly => warping.decay,
            Preset::Paper => warping.paper_decay.unwrap_or(warping.decay),
            Preset::Released => Decay::None,
        }
    }

    fn manipulation_rotation(self, warping: &Warping) -> RotationMode {
        match self {
            Preset::Default | Preset::Paper => warping.rotation,
            Preset::Yawonly | Preset::Released => RotationMode::Full,
        }
    }

    fn anchors_manipulation_at_grasp(self) -> bool {
        self == Preset::Default
    }

    fn rotates_back_to_demo(self) -> bool {
        matches!(self, Preset::Yawonly | Preset::Released)
    }

    fn descent(self, warping: &Warping) -> Option<Descent> {
        (self == Preset::Default && warping.descent_height > 0.0).then_some(Descent {
            height: warping.descent_height,
            frames: warping.descent_frames,
        })
    }

    fn ik_rule(self) -> IkRule {
        match self {
            Preset::Released => IkRule::Released,
            Preset::Default | Preset::Paper | Preset::Yawonly => IkRule::Refuse,
        }
    }
}
