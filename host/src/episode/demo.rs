//! Demonstration files (`assets/demos/<task>.json`): the object's initial
//! state and one 8-D command per 30 Hz frame, with where the demonstration
//! came from. The format is documented in `assets/demos/README.md`; a user
//! can drop in a teleoperated demonstration written the same way.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::keyframes::Script;
use crate::io::atomic::{WriteError, write_json};
use crate::robot::controller::{CommandError, parse_command};
use crate::sim::body::{Body, BodyError, ParticleState};
use crate::sim::simulator::FRAME_RATE;

/// The `format` every demonstration file carries.
pub const FORMAT: &str = "deformgen-demo";

/// The version of the format this build reads and writes.
pub const VERSION: u32 = 1;

/// Why a demonstration could not be read, used or written.
#[derive(Debug, Error)]
pub enum DemoError {
    /// The file could not be read.
    #[error("cannot read demonstration {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid demonstration JSON.
    #[error("demonstration {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the JSON reader said, with line and column.
        source: serde_json::Error,
    },
    /// The `format` or `version` is not one this build reads.
    #[error(
        "demonstration {path}: format `{format}` version {version}; this build reads `{FORMAT}` version {VERSION}"
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The format found.
        format: String,
        /// The version found.
        version: u32,
    },
    /// The frame rate is not the simulator's.
    #[error(
        "demonstration {path}: recorded at {fps} frames/s, but commands must be at {FRAME_RATE}"
    )]
    FrameRate {
        /// The file.
        path: PathBuf,
        /// The rate found.
        fps: f32,
    },
    /// The demonstration is for another task.
    #[error("demonstration {path} is for task `{found}`, not `{expected}`")]
    WrongTask {
        /// The file.
        path: PathBuf,
        /// The task it names.
        found: String,
        /// The task it was used for.
        expected: String,
    },
    /// There are no commands.
    #[error("demonstration {path} has no commands")]
    NoCommands {
        /// The file.
        path: PathBuf,
    },
    /// A command is not a valid 8-D command.
    #[error("demonstration {path}: command of frame {frame}: {source}")]
    Command {
        /// The file.
        path: PathBuf,
        /// The frame (from 0).
        frame: usize,
        /// Why it was refused.
        source: CommandError,
    },
    /// The initial state does not fit the task's object.
    #[error("demonstration {path}: initial_state: {source}")]
    InitialState {
        /// The file.
        path: PathBuf,
        /// Why.
        source: BodyError,
    },
    /// The file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
}

/// Where a demonstration came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Source {
    /// A scripted expert; its keyframes expand to the commands.
    Scripted(Script),
    /// Recorded from a person or another program.
    Recorded {
        /// How, for people.
        description: String,
    },
}

/// A demonstration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Demo {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// The task's name.
    pub task: String,
    /// Frames per second of the commands (30).
    pub fps: f32,
    /// Where the demonstration came from.
    pub source: Source,
    /// Object particle positions at frame 0, in the object's own particle order (metres).
    pub initial_state: Vec<[f32; 3]>,
    /// One command per frame: [x, y, z, qw, qx, qy, qz, gripper], base frame, gripper 0 open.
    pub commands: Vec<[f32; 8]>,
}

impl Demo {
    /// A demonstration of `task` from `source`, starting from `body` in `state`.
    pub fn new(
        task: &str,
        source: Source,
        body: &Body,
        state: &ParticleState,
        commands: Vec<[f32; 8]>,
    ) -> Self {
        Self {
            format: FORMAT.into(),
            version: VERSION,
            task: task.into(),
            fps: FRAME_RATE,
            source,
            initial_state: body.arrays_in_original_order(state),
            commands,
        }
    }

    /// Reads a demonstration and checks its format, frame rate and commands.
    pub fn from_file(path: &Path) -> Result<Self, DemoError> {
        let text = std::fs::read_to_string(path).map_err(|source| DemoError::Read {
            path: path.into(),
            source,
        })?;
        let demo: Demo = serde_json::from_str(&text).map_err(|source| DemoError::Parse {
            path: path.into(),
            source,
        })?;
        if demo.format != FORMAT || demo.version != VERSION {
            return Err(DemoError::Version {
                path: path.into(),
                format: demo.format,
                version: demo.version,
            });
        }
        if demo.fps != FRAME_RATE {
            return Err(DemoError::FrameRate {
                path: path.into(),
                fps: demo.fps,
            });
        }
        if demo.commands.is_empty() {
            return Err(DemoError::NoCommands { path: path.into() });
        }
        for (frame, command) in demo.commands.iter().enumerate() {
            parse_command(command).map_err(|source| DemoError::Command {
                path: path.into(),
                frame,
                source,
            })?;
        }
        Ok(demo)
    }

    /// Writes the demonstration as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<(), DemoError> {
        Ok(write_json(path, self)?)
    }

    /// The initial state for `body` of task `task`, checked (`path` names the file in errors).
    pub fn initial_state_for(
        &self,
        path: &Path,
        task: &str,
        body: &Body,
    ) -> Result<ParticleState, DemoError> {
        if self.task != task {
            return Err(DemoError::WrongTask {
                path: path.into(),
                found: self.task.clone(),
                expected: task.into(),
            });
        }
        let positions: Vec<Vec3> = self.initial_state.iter().map(|p| Vec3::from(*p)).collect();
        body.state_from_original_order(&positions)
            .map_err(|source| DemoError::InitialState {
                path: path.into(),
                source,
            })
    }
}

/// The grasp frame of a demonstration (pipeline.md): the end of the longest
/// run of frames whose gripper command rises by more than 0.01 per frame.
/// `None` when the gripper never closes.
pub fn grasp_frame(commands: &[[f32; 8]]) -> Option<usize> {
    let mut best: Option<(usize, usize)> = None;
    let mut run = 0;
    for frame in 1..commands.len() {
        if commands[frame][7] - commands[frame - 1][7] > 0.01 {
            run += 1;
            if best.is_none_or(|(length, _)| run > length) {
                best = Some((run, frame));
            }
        } else {
            run = 0;
        }
    }
    best.map(|(_, frame)| frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::material::{Material, SpringParams};
    use crate::sim::shape::{Placement, ShapeSpec};

    fn body() -> Body {
        let shape = ShapeSpec::Rope {
            length: 0.05,
            radius: 0.005,
            spacing: 0.005,
        };
        let points = shape.sample(&Placement::default()).unwrap();
        Body::from_rest_positions(&points, &SpringParams::default(), Material::default()).unwrap()
    }

    fn demo(body: &Body) -> Demo {
        let source = Source::Recorded {
            description: "test".into(),
        };
        let still = [0.3, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, 0.0];
        Demo::new("rope", source, body, &body.rest_state(), vec![still; 3])
    }

    /// Writes `demo` as JSON with `from` replaced by `to` and reads it back.
    fn edited(demo: &Demo, from: &str, to: &str) -> Result<Demo, DemoError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("demo.json");
        let text = serde_json::to_string_pretty(demo).unwrap();
        assert!(text.contains(from), "no `{from}` in the demo");
        std::fs::write(&path, text.replacen(from, to, 1)).unwrap();
        Demo::from_file(&path)
    }

    #[test]
    fn the_grasp_frame_ends_the_longest_closing_run() {
        let with = |grippers: &[f32]| {
            grippers
                .iter()
                .map(|&g| [0.3, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, g])
                .collect::<Vec<_>>()
        };
        let commands = with(&[0.0, 0.2, 0.4, 0.4, 0.5, 0.6, 0.7, 0.8, 0.8, 0.0]);
        assert_eq!(grasp_frame(&commands), Some(7));
        assert_eq!(grasp_frame(&with(&[0.0, 0.005, 0.01, 0.0])), None);
        assert_eq!(grasp_frame(&[]), None);
    }

    #[test]
    fn a_saved_demo_reads_back_and_restores_the_state_in_storage_order() {
        let body = body();
        let demo = demo(&body);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("demo.json");
        demo.save(&path).unwrap();
        let read = Demo::from_file(&path).unwrap();
        assert_eq!(read, demo);
        let state = read.initial_state_for(&path, "rope", &body).unwrap();
        assert_eq!(state.x, body.rest().to_vec());
    }

    #[test]
    fn bad_demos_are_refused_with_what_is_wrong() {
        let body = body();
        let demo = demo(&body);
        let message = |from: &str, to: &str| edited(&demo, from, to).unwrap_err().to_string();
        assert!(
            message("\"version\": 1", "\"version\": 7").contains("version 7; this build reads")
        );
        assert!(message("\"fps\": 30.0", "\"fps\": 15.0").contains("recorded at 15 frames/s"));
        assert!(message("\"commands\": [", "\"commands\": [[1, 2], ").contains("demo.json"));
        assert!(
            message("\"task\": \"rope\"", "\"tusk\": \"rope\"").contains("unknown field `tusk`")
        );
        assert!(message("\"fps\": 30.0,", "").contains("missing field `fps`"));
        let mut nan = demo.clone();
        nan.commands[2][1] = f32::NAN;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("nan.json");
        // JSON has no NaN: serde_json writes null, which is refused as not a number.
        nan.save(&path).unwrap();
        let refused = Demo::from_file(&path).unwrap_err().to_string();
        assert!(
            refused.contains("nan.json") && refused.contains("null"),
            "{refused}"
        );
        let mut tilted = demo.clone();
        tilted.commands[1][3] = 0.5;
        tilted.save(&path).unwrap();
        let refused = Demo::from_file(&path).unwrap_err().to_string();
        assert!(
            refused.contains("command of frame 1") && refused.contains("norm"),
            "{refused}"
        );
        let mut empty = demo.clone();
        empty.commands.clear();
        empty.save(&path).unwrap();
        assert!(
            Demo::from_file(&path)
                .unwrap_err()
                .to_string()
                .contains("has no commands")
        );
        let wrong_task = demo.initial_state_for(&path, "cloth", &body).unwrap_err();
        assert!(
            wrong_task
                .to_string()
                .contains("is for task `rope`, not `cloth`")
        );
        let mut short = demo.clone();
        short.initial_state.pop();
        let wrong_size = short.initial_state_for(&path, "rope", &body).unwrap_err();
        assert!(
            wrong_size
                .to_string()
                .contains("initial_state: positions has")
        );
    }
}
