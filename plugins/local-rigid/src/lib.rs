//! DG* (the released `txy`): a Kabsch fit of the K source particles nearest
//! the anchor frame's tool position (the grasp) onto their target
//! positions; its turn about world z and its xy translation, scaled by the
//! decay's alpha, move every frame: about those particles' centroid
//! (`pivot = "centroid"`, ours), or about the world origin followed by the
//! fit's own xy translation (`pivot = "origin"`, the released code; the
//! same motion when alpha is 1 and the fit turns only about z). `query = "flange"` picks the particles
//! nearest the flange, 0.172 m behind the tool centre point. Preset
//! `released`: the origin pivot and the flange query.

use deformgen_ipc_schemas::export_warp_plugin;
use deformgen_ipc_schemas::plugin::author::{Warp, WarpInput};
use deformgen_warp_math::{
    Neighbours, Pose, Preset, Query, TOOL_OFFSET, WarpParams, check_states, displacements, kabsch,
};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

/// What the turn is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Pivot {
    /// The fitted particles' centroid, then their centroid's xy shift.
    Centroid,
    /// The world origin, then the fit's xy translation.
    Origin,
}

/// Particles in the fit when the call names no `k`.
const DEFAULT_K: usize = 5;

/// The task's own options for the local rigid transfer
/// (`[warping.methods.local-rigid]`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Options {
    /// The frame whose tool position picks the particles (the grasp).
    anchor_frame: usize,
    /// Overrides the preset's pivot.
    pivot: Option<Pivot>,
    /// Overrides the preset's query point.
    query: Option<Query>,
    /// Flange to tool centre point (metres).
    tool_offset: f64,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            anchor_frame: 0,
            pivot: None,
            query: None,
            tool_offset: TOOL_OFFSET,
        }
    }
}

/// The plugin.
#[derive(Default)]
pub struct LocalRigid;

impl Warp for LocalRigid {
    const NAME: &'static str = "local-rigid";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), String> {
        // The call's `k` (5 when absent), decay and preset; its rotation
        // mode is not used: the transfer turns about world z only.
        let params: WarpParams<Options> = input.params()?;
        let options = &params.method;
        check_states(input.source, input.target)?;
        let anchor = input.trajectory.get(options.anchor_frame).ok_or_else(|| {
            format!(
                "anchor_frame {} is past the trajectory's {} frames",
                options.anchor_frame,
                input.trajectory.len()
            )
        })?;
        let anchor = Pose::from_command(anchor)?;
        // Every other preset is ours.
        let released = params.preset == Preset::Released;
        let query = options
            .query
            .unwrap_or(if released { Query::Flange } else { Query::Tcp });
        let pivot = options.pivot.unwrap_or(if released {
            Pivot::Origin
        } else {
            Pivot::Centroid
        });
        let k = params.k.unwrap_or(DEFAULT_K).clamp(1, input.source.len());
        let near =
            Neighbours::new(input.source, k).nearest(&query.point(&anchor, options.tool_offset), k);
        let (source, displacement) = displacements(input.source, input.target);
        let from: Vec<Vector3<f64>> = near.iter().map(|&(i, _)| source[i]).collect();
        let to: Vec<Vector3<f64>> = near
            .iter()
            .map(|&(i, _)| source[i] + displacement[i])
            .collect();
        let (rotation, translation) = kabsch(&from, &to);
        let m = rotation.matrix();
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        let n = from.len() as f64;
        let (centre, shift) = match pivot {
            Pivot::Centroid => {
                let centre = from.iter().sum::<Vector3<f64>>() / n;
                let moved = to.iter().sum::<Vector3<f64>>() / n;
                (
                    centre,
                    Vector3::new(moved.x - centre.x, moved.y - centre.y, 0.0),
                )
            }
            Pivot::Origin => (
                Vector3::zeros(),
                Vector3::new(translation.x, translation.y, 0.0),
            ),
        };
        let frames = input.trajectory.len();
        for (t, (command, o)) in input.trajectory.iter().zip(out.iter_mut()).enumerate() {
            let pose = Pose::from_command(command)?;
            let alpha = params.decay.alpha(t, frames);
            let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), alpha * yaw);
            let warped = Pose {
                position: turn * (pose.position - centre) + centre + shift * alpha,
                rotation: turn * pose.rotation,
            };
            *o = warped.to_command(command[7], &pose.rotation);
        }
        Ok(())
    }
}

export_warp_plugin!(LocalRigid);
