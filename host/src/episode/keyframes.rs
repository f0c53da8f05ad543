//! Scripted experts: a demonstration described by keyframes of the tool
//! (position, yaw about the table normal with the tool pointing down, and
//! gripper closure), expanded to one 8-D command per 30 Hz frame by linear
//! interpolation between keyframes.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use crate::robot::controller::{to_command, tool_down};
use nalgebra::{Isometry3, Translation3};

/// Why a keyframe script could not be used.
#[derive(Debug, Error)]
pub enum KeyframeError {
    /// The file could not be read.
    #[error("cannot read keyframe file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a valid script (missing field, unknown key, wrong type).
    #[error("keyframe file {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the TOML reader said.
        source: toml::de::Error,
    },
    /// A keyframe is out of order, out of range or not finite.
    #[error("keyframe {index}: {problem}")]
    Invalid {
        /// Which keyframe (from 0).
        index: usize,
        /// What is wrong.
        problem: String,
    },
    /// The script has no keyframes.
    #[error("the script has no keyframes; give at least one, at frame 0")]
    Empty,
}

/// The last frame a script may reach: its commands are one per frame.
pub const MAX_FRAME: usize = 108_000;

/// The tool at one frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Keyframe {
    /// The 30 Hz frame this keyframe is reached at.
    pub frame: usize,
    /// Tool centre point in the base frame (metres).
    pub position: [f32; 3],
    /// Turn of the downward-pointing tool about world z (degrees); 0 puts the jaw along world y.
    #[serde(default)]
    pub yaw_deg: f32,
    /// Gripper closure, 0 open to 1 closed.
    pub gripper: f32,
    /// What happens on the way to this keyframe, for people.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// A scripted expert.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Script {
    /// The task it solves.
    pub task: String,
    /// What the expert does, for people.
    pub description: String,
    /// The keyframes, by increasing frame, the first at frame 0.
    pub keyframes: Vec<Keyframe>,
}

impl Script {
    /// Reads a script from a TOML file.
    pub fn from_file(path: &Path) -> Result<Self, KeyframeError> {
        let text = std::fs::read_to_string(path).map_err(|source| KeyframeError::Read {
            path: path.into(),
            source,
        })?;
        toml::from_str(&text).map_err(|source| KeyframeError::Parse {
            path: path.into(),
            source,
        })
    }

    /// The 8-D command of every frame from 0 to the last keyframe.
    pub fn commands(&self) -> Result<Vec<[f32; 8]>, KeyframeError> {
        self.check()?;
        let mut commands = Vec::new();
        let first = &self.keyframes[0];
        commands.push(command_at(first, first, 0.0));
        for pair in self.keyframes.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            let span = (b.frame - a.frame) as f32;
            for frame in a.frame + 1..=b.frame {
                commands.push(command_at(a, b, (frame - a.frame) as f32 / span));
            }
        }
        Ok(commands)
    }

    fn check(&self) -> Result<(), KeyframeError> {
        let first = self.keyframes.first().ok_or(KeyframeError::Empty)?;
        let invalid = |index, problem: String| Err(KeyframeError::Invalid { index, problem });
        if first.frame != 0 {
            return invalid(
                0,
                format!("is at frame {}; the first must be at 0", first.frame),
            );
        }
        for (index, k) in self.keyframes.iter().enumerate() {
            if !(k.position.iter().all(|v| v.is_finite()) && k.yaw_deg.is_finite()) {
                return invalid(index, "position and yaw must be finite".into());
            }
            if !(0.0..=1.0).contains(&k.gripper) {
                return invalid(index, format!("gripper {} is outside [0, 1]", k.gripper));
            }
            if k.frame > MAX_FRAME {
                return invalid(
                    index,
                    format!(
                        "frame {} is past the last frame a script may have, {MAX_FRAME} (an hour at 30 Hz)",
                        k.frame
                    ),
                );
            }
            if index > 0 && k.frame <= self.keyframes[index - 1].frame {
                return invalid(
                    index,
                    format!(
                        "frame {} does not come after the previous keyframe's {}",
                        k.frame,
                        self.keyframes[index - 1].frame
                    ),
                );
            }
        }
        Ok(())
    }
}

/// The command a fraction `t` of the way from `a` to `b`.
fn command_at(a: &Keyframe, b: &Keyframe, t: f32) -> [f32; 8] {
    let lerp = |p: f32, q: f32| (p + (q - p) * t) as f64;
    let position = Translation3::new(
        lerp(a.position[0], b.position[0]),
        lerp(a.position[1], b.position[1]),
        lerp(a.position[2], b.position[2]),
    );
    let yaw = lerp(a.yaw_deg, b.yaw_deg).to_radians();
    let gripper = lerp(a.gripper, b.gripper) as f32;
    to_command(&Isometry3::from_parts(position, tool_down(yaw)), gripper)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(frame: usize, x: f32, yaw_deg: f32, gripper: f32) -> Keyframe {
        Keyframe {
            frame,
            position: [x, 0.0, 0.2],
            yaw_deg,
            gripper,
            note: String::new(),
        }
    }

    fn script(keyframes: Vec<Keyframe>) -> Script {
        Script {
            task: "rope".into(),
            description: "test".into(),
            keyframes,
        }
    }

    #[test]
    fn keyframes_expand_to_one_command_per_frame_by_interpolation() {
        let s = script(vec![key(0, 0.3, 0.0, 0.0), key(10, 0.4, 90.0, 1.0)]);
        let commands = s.commands().unwrap();
        assert_eq!(commands.len(), 11);
        assert!((commands[5][0] - 0.35).abs() < 1e-6);
        assert!((commands[5][7] - 0.5).abs() < 1e-6);
        // Half way the tool has turned 45 degrees: q = Rz(45) Rx(180) = (0, cos 22.5, sin 22.5, 0).
        let half = std::f32::consts::FRAC_PI_8;
        let q = &commands[5][3..7];
        assert!(q[0].abs() < 1e-6 && (q[1] - half.cos()).abs() < 1e-6);
        assert!(
            (q[2] - half.sin()).abs() < 1e-6 && q[3].abs() < 1e-6,
            "{q:?}"
        );
        assert_eq!(commands[10][7], 1.0);
    }

    #[test]
    fn bad_scripts_are_refused_with_the_keyframe_named() {
        let late = script(vec![key(3, 0.3, 0.0, 0.0)]).commands().unwrap_err();
        assert!(late.to_string().contains("keyframe 0: is at frame 3"));
        let backwards = script(vec![key(0, 0.3, 0.0, 0.0), key(0, 0.3, 0.0, 0.0)]);
        assert!(
            backwards
                .commands()
                .unwrap_err()
                .to_string()
                .contains("keyframe 1: frame 0 does not come after")
        );
        let squeezed = script(vec![key(0, 0.3, 0.0, 1.5)]).commands().unwrap_err();
        assert!(squeezed.to_string().contains("gripper 1.5 is outside"));
        assert!(matches!(
            script(vec![]).commands(),
            Err(KeyframeError::Empty)
        ));
        let far = script(vec![key(0, 0.3, 0.0, 0.0), key(1 << 32, 0.3, 0.0, 0.0)]);
        let far = far.commands().unwrap_err().to_string();
        assert!(
            far.contains("keyframe 1: frame 4294967296 is past the last frame"),
            "{far}"
        );
    }
}
