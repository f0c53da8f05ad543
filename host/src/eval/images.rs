//! What the policy's images are: the rendered frames, or those frames after
//! the H.264 round trip of `generate`'s videos, as a policy trained on the
//! videos saw them.

use serde::{Deserialize, Serialize};

use crate::pipeline::record_episode::FPS;
use crate::record::video::{VideoError, VideoRoundTrip};

/// The images an observation carries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObservationImages {
    /// The frames as rendered.
    #[default]
    Rendered,
    /// Each camera's frames encoded and decoded as a dataset's videos are,
    /// one stream per episode.
    Video,
}

impl crate::names::Named for ObservationImages {
    const ALL: &'static [Self] = &[Self::Rendered, Self::Video];

    fn name(self) -> &'static str {
        ObservationImages::name(self)
    }

    fn help(self) -> &'static str {
        match self {
            Self::Rendered => "The frames as rendered",
            Self::Video => {
                "Each camera's frames encoded and decoded as a dataset's videos are, one stream per episode"
            }
        }
    }
}

impl ObservationImages {
    /// The name on the command line and in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Rendered => "rendered",
            Self::Video => "video",
        }
    }

    /// Whether these are the frames as rendered (the default).
    pub fn is_rendered(&self) -> bool {
        *self == Self::Rendered
    }

    /// The `eval` arguments that ask for these images (none for the default).
    pub fn eval_args(self) -> Vec<String> {
        match self {
            Self::Rendered => Vec::new(),
            other => vec!["--images".into(), other.name().into()],
        }
    }
}

/// One episode's two camera streams through the datasets' codec
/// ([`ObservationImages::Video`]).
pub struct EpisodeImages {
    front: VideoRoundTrip,
    wrist: VideoRoundTrip,
}

impl EpisodeImages {
    /// The streams of an episode of `size` (width, height) frames.
    pub fn new(size: (usize, usize)) -> Result<Self, VideoError> {
        Ok(Self {
            front: VideoRoundTrip::new(size, FPS)?,
            wrist: VideoRoundTrip::new(size, FPS)?,
        })
    }

    /// Turns this frame's rendered `front` and `wrist` images into the
    /// ones the policy is shown.
    pub fn show(&mut self, front: &mut [u8], wrist: &mut [u8]) -> Result<(), VideoError> {
        self.front.pass(front)?;
        self.wrist.pass(wrist)
    }
}
