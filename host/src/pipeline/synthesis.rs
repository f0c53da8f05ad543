//! Trajectory synthesis (pipeline.md, stage 2): the source demonstration
//! transferred to a new state by a warp plugin, in four phases: approach
//! from the demonstration's first pose to the warped grasp pose (position
//! interpolated, rotation by SLERP, gripper open; under `default` the last
//! frames straight down onto the grasp), grasp (gripper closing on
//! a ramp), rotate back (SLERP to the warped manipulation's first rotation,
//! or, in the released presets, the demonstration's grasp rotation) and
//! manipulation (the demonstration from its grasp frame on, resampled:
//! positions and gripper linearly, rotations nearest-lower; then warped,
//! so the decay runs over the resampled frames).

use deformgen_ipc_schemas::plugin::author::WarpInput;
use deformgen_warp_math::{Pose, WarpParams, slerp};
use serde::Serialize;
use thiserror::Error;

use super::approach::approach;
use super::preset::{HostChoices, Preset};
use crate::plugin::{CallError, Plugin};
use crate::task::spec::{Decay, RotationMode, Warping};

/// Why a trajectory could not be synthesised.
#[derive(Debug, Error)]
pub enum SynthesisError {
    /// The demonstration never closes the gripper.
    #[error(
        "the demonstration has no grasp frame (its gripper command never rises by more than 0.01 per frame)"
    )]
    NoGrasp,
    /// A phase has no frames.
    #[error("warping.{phase} must be at least 1")]
    EmptyPhase {
        /// The phase's field.
        phase: &'static str,
    },
    /// The plugin failed.
    #[error(transparent)]
    Plugin(#[from] CallError),
    /// A pose of the demonstration or of the warp is not a pose.
    #[error("{0}")]
    BadPose(String),
}

/// Where each phase starts, in frames: approach, grasp, rotate back, manipulation, end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Phases {
    /// First frame of the approach (0).
    pub approach: usize,
    /// First frame of the grasp.
    pub grasp: usize,
    /// First frame of the rotation back.
    pub rotate: usize,
    /// First frame of the manipulation.
    pub manipulation: usize,
    /// Frames in all.
    pub end: usize,
}

/// A synthesised trajectory.
#[derive(Clone, Debug)]
pub struct Synthesised {
    /// One 8-D command per frame.
    pub commands: Vec<[f32; 8]>,
    /// The phase boundaries.
    pub phases: Phases,
}

/// What every call of a warp plugin carries besides its own `k`, decay
/// and rotation: the run's preset and the task's options for the method.
#[derive(Clone, Debug, Default)]
pub struct Method {
    /// The synthesis preset.
    pub preset: Preset,
    /// The task's `[warping.methods.<name>]` table (empty when absent).
    pub options: serde_json::Map<String, serde_json::Value>,
}

impl Method {
    /// Method `name` of the task's `warping` under `preset`.
    pub fn new(name: &str, preset: Preset, warping: &Warping) -> Self {
        Self {
            preset,
            options: warping.method_options(name),
        }
    }

    /// The parameters of one call: `k` nearest particles (the method's own
    /// choice when `None`), `decay` and `rotation`, the same fields for
    /// every warp plugin.
    pub fn params(&self, k: Option<usize>, decay: Decay, rotation: RotationMode) -> String {
        let params = WarpParams {
            k,
            decay,
            rotation,
            preset: self.preset,
            method: &self.options,
        };
        serde_json::to_string(&params).expect("warp parameters serialise")
    }
}

/// `frames` resampled to `count`: positions and gripper linearly, rotations nearest-lower.
pub fn resample(frames: &[[f32; 8]], count: usize) -> Vec<[f32; 8]> {
    let last = frames.len().saturating_sub(1);
    (0..count)
        .map(|i| {
            let s = if count > 1 {
                i as f64 * last as f64 / (count - 1) as f64
            } else {
                0.0
            };
            let (lo, hi) = (s.floor() as usize, (s.ceil() as usize).min(last));
            let f = (s - lo as f64) as f32;
            let mut out = frames[lo];
            for k in [0, 1, 2, 7] {
                out[k] = frames[lo][k] + (frames[hi][k] - frames[lo][k]) * f;
            }
            out
        })
        .collect()
}

/// Synthesises the trajectory for `target` from the demonstration `demo`
/// recorded on `source`, warped by `plugin` as `method`, with the task's `warping`.
pub fn synthesise(
    plugin: &Plugin,
    method: &Method,
    warping: &Warping,
    source: &[[f32; 3]],
    target: &[[f32; 3]],
    demo: &[[f32; 8]],
) -> Result<Synthesised, SynthesisError> {
    let grasp = crate::episode::demo::grasp_frame(demo).ok_or(SynthesisError::NoGrasp)?;
    for (phase, n) in [
        ("approach_frames", warping.approach_frames),
        ("grasp_frames", warping.grasp_frames),
        ("rotate_frames", warping.rotate_frames),
        ("manipulation_frames", warping.manipulation_frames),
    ] {
        if n == 0 {
            return Err(SynthesisError::EmptyPhase { phase });
        }
    }
    let warp = |trajectory: &[[f32; 8]], params: &str| -> Result<Vec<[f32; 8]>, CallError> {
        let mut out = trajectory.to_vec();
        let input = WarpInput {
            source,
            target,
            trajectory,
            params,
        };
        plugin.warp(&input, &mut out)?;
        Ok(out)
    };
    let grasp_params = method.params(Some(warping.grasp_k), Decay::None, warping.rotation);
    let grasp_pose = warp(&demo[grasp..=grasp], &grasp_params)?[0];
    let manipulation_params = method.params(
        warping.manipulation_k,
        method.preset.decay(warping),
        method.preset.manipulation_rotation(warping),
    );
    // Resampled first, so the decay's alpha runs over the resampled frames (the released code).
    let mut manipulation = warp(
        &resample(&demo[grasp..], warping.manipulation_frames),
        &manipulation_params,
    )?;
    if method.preset.anchors_manipulation_at_grasp() {
        // The manipulation starts where the grasp closed: the gap between the
        // two warps (grasp K against manipulation K) fades with the decay.
        let frames = manipulation.len();
        let decay = method.preset.decay(warping);
        let gap = [0, 1, 2].map(|k| grasp_pose[k] - manipulation[0][k]);
        for (t, frame) in manipulation.iter_mut().enumerate() {
            let alpha = decay.alpha(t, frames) as f32;
            for k in 0..3 {
                frame[k] += gap[k] * alpha;
            }
        }
    }
    let pose = |c: &[f32; 8]| Pose::from_command(c).map_err(SynthesisError::BadPose);
    let first = pose(&demo[0])?;
    let at_grasp = pose(&grasp_pose)?;
    let back_rotation = match method.preset.rotates_back_to_demo() {
        true => pose(&demo[grasp])?.rotation,
        false => pose(&manipulation[0])?.rotation,
    };
    let descent = method.preset.descent(warping);
    let like = &first.rotation;
    let mut commands: Vec<[f32; 8]> = approach(first, at_grasp, warping.approach_frames, descent)
        .iter()
        .map(|pose| pose.to_command(0.0, like))
        .collect();
    let n = warping.grasp_frames;
    for i in 0..n {
        let closure = demo[grasp][7] * (i + 1) as f32 / n as f32;
        commands.push(at_grasp.to_command(closure, like));
    }
    let n = warping.rotate_frames;
    for i in 0..n {
        let t = (i + 1) as f64 / n as f64;
        let rotation = slerp(&at_grasp.rotation, &back_rotation, t);
        commands.push(
            Pose {
                position: at_grasp.position,
                rotation,
            }
            .to_command(demo[grasp][7], like),
        );
    }
    let grasp_start = warping.approach_frames;
    let rotate = grasp_start + warping.grasp_frames;
    let manipulation_start = rotate + warping.rotate_frames;
    commands.extend(manipulation);
    Ok(Synthesised {
        phases: Phases {
            approach: 0,
            grasp: grasp_start,
            rotate,
            manipulation: manipulation_start,
            end: commands.len(),
        },
        commands,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_keeps_the_ends_interpolates_positions_and_takes_lower_rotations() {
        let frames: Vec<[f32; 8]> = (0..5)
            .map(|k| {
                [
                    k as f32,
                    0.0,
                    0.0,
                    1.0,
                    0.0,
                    0.0,
                    k as f32 * 0.0,
                    k as f32 * 0.25,
                ]
            })
            .collect();
        let out = resample(&frames, 9);
        assert_eq!(out.len(), 9);
        assert_eq!(out[0], frames[0]);
        assert_eq!(out[8], frames[4]);
        assert!((out[1][0] - 0.5).abs() < 1e-6 && (out[1][7] - 0.125).abs() < 1e-6);
        assert_eq!(resample(&frames[..1], 3), vec![frames[0]; 3]);
    }

    #[test]
    fn a_task_s_method_table_reaches_that_method_s_calls_whatever_the_preset() {
        let warping: Warping = toml::from_str(
            r#"
            grasp_k = 5
            decay = { kind = "none" }
            rotation = "yaw"
            approach_frames = 120
            grasp_frames = 30
            rotate_frames = 30
            manipulation_frames = 300
            [methods.field]
            query = "tcp"
            "#,
        )
        .expect("a valid warping table");
        let call = |name: &str| {
            let method = Method::new(name, Preset::Released, &warping);
            let params = method.params(None, Decay::None, RotationMode::Full);
            let params: serde_json::Value = serde_json::from_str(&params).expect("JSON");
            (params["preset"].clone(), params["method"].clone())
        };
        assert_eq!(
            call("field"),
            ("released".into(), serde_json::json!({"query": "tcp"}))
        );
        assert_eq!(
            call("local-rigid"),
            ("released".into(), serde_json::json!({}))
        );
    }
}
