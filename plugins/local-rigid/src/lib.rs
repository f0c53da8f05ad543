//! DG* (the released `txy`): a Kabsch fit of the K source particles nearest
//! the anchor frame's tool position (the grasp) onto their target
//! positions; its turn about world z and its xy translation, scaled by the
//! decay's alpha, move every frame about those particles' centroid.

use deformgen_ipc_schemas::export_warp_plugin;
use deformgen_ipc_schemas::plugin::author::{Warp, WarpInput};
use deformgen_warp_math::{Decay, Neighbours, Pose, check_states, displacements, kabsch};
use nalgebra::{UnitQuaternion, Vector3};
use serde::Deserialize;

#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Params {
    /// Particles in the fit.
    k: usize,
    decay: Decay,
    /// The frame whose tool position picks the particles (the grasp).
    anchor_frame: usize,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            k: 5,
            decay: Decay::None,
            anchor_frame: 0,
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
        let params: Params = input.params()?;
        check_states(input.source, input.target)?;
        let anchor = input.trajectory.get(params.anchor_frame).ok_or_else(|| {
            format!(
                "anchor_frame {} is past the trajectory's {} frames",
                params.anchor_frame,
                input.trajectory.len()
            )
        })?;
        let anchor = Pose::from_command(anchor)?;
        let k = params.k.clamp(1, input.source.len());
        let near = Neighbours::new(input.source, k).nearest(&anchor.position, k);
        let (source, displacement) = displacements(input.source, input.target);
        let from: Vec<Vector3<f64>> = near.iter().map(|&(i, _)| source[i]).collect();
        let to: Vec<Vector3<f64>> = near
            .iter()
            .map(|&(i, _)| source[i] + displacement[i])
            .collect();
        let (rotation, _) = kabsch(&from, &to);
        let m = rotation.matrix();
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        let n = from.len() as f64;
        let (centre, moved) = (
            from.iter().sum::<Vector3<f64>>() / n,
            to.iter().sum::<Vector3<f64>>() / n,
        );
        let shift = Vector3::new(moved.x - centre.x, moved.y - centre.y, 0.0);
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
