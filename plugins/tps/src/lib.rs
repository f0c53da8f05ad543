//! SoftMimicGen's warp: a 3-D thin-plate spline (kernel U(r) = -r) fitted
//! on corresponding particles, source to target, with a bending
//! regulariser and a small pull of its affine part towards the identity.
//! Positions go through the spline; rotations through its Jacobian,
//! projected onto SO(3). At most `control_points` particles (evenly spaced
//! in the object's order) carry the fit.

use deformgen_ipc_schemas::export_warp_plugin;
use deformgen_ipc_schemas::plugin::author::{Warp, WarpInput};
use deformgen_warp_math::{Pose, WarpParams, check_states, displacements, project_rotation, slerp};
use nalgebra::{DMatrix, Matrix3, UnitQuaternion, Vector3};
use serde::Deserialize;

/// The task's own options for the thin-plate spline (`[warping.methods.tps]`).
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Options {
    /// Bending regulariser.
    bending: f64,
    /// Pull of the affine part towards the identity.
    affine: f64,
    /// Most particles in the fit.
    control_points: usize,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            bending: 0.1,
            affine: 1e-3,
            control_points: 256,
        }
    }
}

/// A fitted spline: f(x) = A^T [1, x] + sum_i w_i U(|x - c_i|).
struct Spline {
    centres: Vec<Vector3<f64>>,
    weights: DMatrix<f64>,
    affine: DMatrix<f64>,
}

impl Spline {
    fn fit(from: &[Vector3<f64>], to: &[Vector3<f64>], p: &Options) -> Result<Self, String> {
        let n = from.len();
        let size = n + 4;
        let mut system = DMatrix::<f64>::zeros(size, size);
        let mut rhs = DMatrix::<f64>::zeros(size, 3);
        for i in 0..n {
            for j in 0..n {
                system[(i, j)] = -(from[i] - from[j]).norm();
            }
            system[(i, i)] += p.bending;
            let row = [1.0, from[i].x, from[i].y, from[i].z];
            for (c, v) in row.iter().enumerate() {
                system[(i, n + c)] = *v;
                system[(n + c, i)] = *v;
            }
            for c in 0..3 {
                rhs[(i, c)] = to[i][c];
            }
        }
        for c in 0..4 {
            system[(n + c, n + c)] = -p.affine;
        }
        // The affine part is pulled towards x -> x: -mu (a - a_identity) on its rows.
        for c in 0..3 {
            rhs[(n + 1 + c, c)] = -p.affine;
        }
        let solution = system
            .lu()
            .solve(&rhs)
            .ok_or("the thin-plate spline system is singular (coincident particles?)")?;
        Ok(Self {
            centres: from.to_vec(),
            weights: solution.rows(0, n).into_owned(),
            affine: solution.rows(n, 4).into_owned(),
        })
    }

    fn eval(&self, x: &Vector3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        let a = &self.affine;
        let mut value = Vector3::new(a[(0, 0)], a[(0, 1)], a[(0, 2)]);
        let mut jacobian = Matrix3::zeros();
        for r in 0..3 {
            for c in 0..3 {
                value[r] += a[(1 + c, r)] * x[c];
                jacobian[(r, c)] = a[(1 + c, r)];
            }
        }
        for (i, centre) in self.centres.iter().enumerate() {
            let d = x - centre;
            let r = d.norm();
            let w = Vector3::new(
                self.weights[(i, 0)],
                self.weights[(i, 1)],
                self.weights[(i, 2)],
            );
            value -= w * r;
            if r > 1e-12 {
                jacobian -= w * (d / r).transpose();
            }
        }
        (value, jacobian)
    }
}

/// The plugin.
#[derive(Default)]
pub struct Tps;

impl Warp for Tps {
    const NAME: &'static str = "tps";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn warp(&self, input: &WarpInput<'_>, out: &mut [[f32; 8]]) -> Result<(), String> {
        // The call's decay; its k, rotation mode and preset are not used:
        // the spline fits up to `control_points` particles and turns freely.
        let params: WarpParams<Options> = input.params()?;
        let options = &params.method;
        check_states(input.source, input.target)?;
        let (source, displacement) = displacements(input.source, input.target);
        let stride = source.len().div_ceil(options.control_points.max(1));
        let from: Vec<Vector3<f64>> = source.iter().step_by(stride).copied().collect();
        let to: Vec<Vector3<f64>> = source
            .iter()
            .zip(&displacement)
            .step_by(stride)
            .map(|(s, d)| s + d)
            .collect();
        let spline = Spline::fit(&from, &to, options)?;
        let frames = input.trajectory.len();
        for (t, (command, o)) in input.trajectory.iter().zip(out.iter_mut()).enumerate() {
            let pose = Pose::from_command(command)?;
            let (moved, jacobian) = spline.eval(&pose.position);
            let alpha = params.decay.alpha(t, frames);
            let rotated =
                project_rotation(&(jacobian * pose.rotation.to_rotation_matrix().matrix()))
                    .map_or(pose.rotation, |r| UnitQuaternion::from_rotation_matrix(&r));
            let warped = Pose {
                position: pose.position + (moved - pose.position) * alpha,
                rotation: slerp(&pose.rotation, &rotated, alpha),
            };
            *o = warped.to_command(command[7], &pose.rotation);
        }
        Ok(())
    }
}

export_warp_plugin!(Tps);
