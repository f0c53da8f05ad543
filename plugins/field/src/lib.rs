//! The paper's deformation-field warp (DG). For each frame's tool position
//! q: the inverse-distance-weighted displacement of its K nearest source
//! particles, the local Jacobian of the deformation from max(4, K) of them,
//! the tool's rotation times that Jacobian projected back onto SO(3), and
//! both applied with the decay's alpha (positions scaled, rotations by
//! SLERP), the rotation change restricted as asked.
//!
//! Presets: `default` (affine Jacobian), `paper` (the paper's Jacobian),
//! `yawonly` (the released code: the paper's Jacobian, the displacements'
//! z zeroed before both the weighting and the Jacobian; with `rotation =
//! "yaw"`, as synthesis asks for the grasp, the rotation change reduced to a
//! turn about the tool's own z; with `rotation = "full"`, as it asks for the
//! manipulation, the full SLERP(R, polar(J R), alpha)), and `released`
//! (`yawonly` queried at the flange).
//!
//! `query = "flange"` takes the displacement and the Jacobian at the flange,
//! `tool_offset` (0.172 m) behind the tool centre point along the tool's z,
//! moves the flange and puts the tool centre point back in front of it
//! along the new rotation.
//! Where the neighbours span less than a plane, the rotation is left as it
//! is (documented fallback); the displacement still applies.

use deformgen_ipc_schemas::export_warp_plugin;
use deformgen_ipc_schemas::plugin::author::{Warp, WarpInput};
use deformgen_warp_math::{
    AllParticles, Jacobian, Neighbours, Pose, Preset, Query, RotationMode, TOOL_OFFSET, WarpParams,
    check_states, displacements, idw, jacobian, own_yaw, project_rotation, restrict, slerp,
};
use nalgebra::UnitQuaternion;
use serde::Deserialize;

/// The task's own options for the field warp (`[warping.methods.field]`).
#[derive(Debug, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Options {
    /// Overrides the preset's Jacobian.
    jacobian: Option<Jacobian>,
    /// Overrides the preset's query point.
    query: Option<Query>,
    /// Flange to tool centre point (metres).
    tool_offset: Option<f64>,
}

/// The plugin.
#[derive(Default)]
pub struct Field;

impl Warp for Field {
    const NAME: &'static str = "field";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), String> {
        // The call's `k` (all particles when absent), decay, rotation and preset.
        let params: WarpParams<Options> = input.params()?;
        let options = &params.method;
        check_states(input.source, input.target)?;
        let n = input.source.len();
        let k = params.k.unwrap_or(n).clamp(1, n);
        let fit = k.max(4).min(n);
        let kind = options.jacobian.unwrap_or(match params.preset {
            Preset::Default => Jacobian::Affine,
            Preset::Paper | Preset::Yawonly | Preset::Released => Jacobian::Paper,
        });
        let yawonly = matches!(params.preset, Preset::Yawonly | Preset::Released);
        let query = options.query.unwrap_or(match params.preset {
            Preset::Released => Query::Flange,
            _ => Query::Tcp,
        });
        let offset = options.tool_offset.unwrap_or(TOOL_OFFSET);
        // The released code zeroes the displacements' z before weighting and fitting.
        let flattened: Vec<[f32; 3]>;
        let target = if yawonly {
            flattened = input
                .source
                .iter()
                .zip(input.target)
                .map(|(s, t)| [t[0], t[1], s[2]])
                .collect();
            &flattened[..]
        } else {
            input.target
        };
        let (source, displacement) = displacements(input.source, target);
        let neighbours = Neighbours::new(input.source, fit);
        let everything = (k == n).then(|| AllParticles::new(input.source, target));
        let frames = input.trajectory.len();
        // With every particle in the fit, the affine Jacobian is one global fit.
        let global = (kind == Jacobian::Affine && fit == n).then(|| {
            let all: Vec<(usize, f64)> = (0..n).map(|i| (i, 0.0)).collect();
            jacobian(kind, &source[0], &all, &source, &displacement)
        });
        for (t, (command, o)) in input.trajectory.iter().zip(out.iter_mut()).enumerate() {
            let pose = Pose::from_command(command)?;
            let q = query.point(&pose, offset);
            // With every particle and one global Jacobian, no neighbour list is needed.
            let mut near = match (&everything, &global) {
                (Some(_), Some(_)) => Vec::new(),
                _ => neighbours.nearest(&q, fit),
            };
            let delta = match &everything {
                Some(all) => all.idw(&q),
                None => {
                    near.sort_unstable_by(|a, b| a.1.total_cmp(&b.1));
                    idw(&near[..k.min(near.len())], &displacement)
                }
            };
            let j = match &global {
                Some(j) => *j,
                None => jacobian(kind, &q, &near, &source, &displacement),
            };
            let rotated = j
                .and_then(|j| project_rotation(&(j * pose.rotation.to_rotation_matrix().matrix())))
                .map_or(pose.rotation, |r| UnitQuaternion::from_rotation_matrix(&r));
            let alpha = params.decay.alpha(t, frames);
            let goal = match params.rotation {
                RotationMode::None => pose.rotation,
                RotationMode::Yaw if yawonly => own_yaw(&pose.rotation, &rotated),
                mode => restrict(mode, &pose.rotation, &rotated),
            };
            let warped = query.pose(
                q + delta * alpha,
                slerp(&pose.rotation, &goal, alpha),
                offset,
            );
            *o = warped.to_command(command[7], &pose.rotation);
        }
        Ok(())
    }
}

export_warp_plugin!(Field);
