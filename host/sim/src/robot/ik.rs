//! Damped-least-squares inverse kinematics: joint angles that put the tool
//! at a pose, found by iterating from a start configuration (the arm's
//! current one), within the joint limits.

use nalgebra::{Isometry3, Matrix6, Vector6};
use thiserror::Error;

use super::kinematics::{Arm, JOINTS};

/// Why no joint angles were found.
#[derive(Debug, Error, PartialEq)]
pub enum IkError {
    /// The target pose has NaN or infinite components.
    #[error("the target pose is not finite")]
    NonFiniteTarget,
    /// The iteration did not reach the target: it is out of reach from the
    /// start configuration within the joint limits.
    #[error(
        "the pose is out of reach: the closest the arm got was {position_error_mm:.1} mm and {angle_error_deg:.2} degrees away"
    )]
    Unreachable {
        /// Remaining position error (mm).
        position_error_mm: f64,
        /// Remaining orientation error (degrees).
        angle_error_deg: f64,
        /// The joint angles the iteration ended at.
        closest: [f64; JOINTS],
    },
}

/// How the solver iterates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkConfig {
    /// Most iterations.
    pub max_iterations: usize,
    /// Damping of the least-squares step far from the target (metres and
    /// radians alike); it shrinks in proportion to the error within that distance.
    pub damping: f64,
    /// Largest joint change per iteration (radians, norm over joints).
    pub max_step: f64,
    /// Done when the position is this close (metres) ...
    pub position_tolerance: f64,
    /// ... and the orientation this close (radians).
    pub angle_tolerance: f64,
}

impl Default for IkConfig {
    fn default() -> Self {
        Self {
            max_iterations: 300,
            damping: 0.05,
            max_step: 0.2,
            position_tolerance: 1e-4,
            angle_tolerance: 1e-3,
        }
    }
}

/// The pose error: translation then rotation (axis times angle), from `tool` to `target`.
fn pose_error(target: &Isometry3<f64>, tool: &Isometry3<f64>) -> Vector6<f64> {
    let p = target.translation.vector - tool.translation.vector;
    let r = (target.rotation * tool.rotation.inverse()).scaled_axis();
    Vector6::new(p.x, p.y, p.z, r.x, r.y, r.z)
}

/// Joint angles, starting from `start`, that put the tool of `arm` at `target`.
pub fn solve(
    arm: &Arm,
    target: &Isometry3<f64>,
    start: &[f64; JOINTS],
    config: &IkConfig,
) -> Result<[f64; JOINTS], IkError> {
    let finite = target
        .translation
        .vector
        .iter()
        .chain(target.rotation.coords.iter())
        .all(|v| v.is_finite());
    if !finite {
        return Err(IkError::NonFiniteTarget);
    }
    let clamp = |q: &mut [f64; JOINTS]| {
        for (v, (lo, hi)) in q.iter_mut().zip(&arm.limits) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let mut q = *start;
    clamp(&mut q);
    let mut error = Vector6::zeros();
    for _ in 0..config.max_iterations {
        let (tool, j) = arm.jacobian(&q);
        error = pose_error(target, &tool);
        let (position, angle) = (
            error.fixed_rows::<3>(0).norm(),
            error.fixed_rows::<3>(3).norm(),
        );
        if position <= config.position_tolerance && angle <= config.angle_tolerance {
            return Ok(q);
        }
        // Damping fades near the target, so the last steps converge like Gauss-Newton.
        let damping = config.damping * (error.norm() / config.damping).min(1.0);
        let jjt = &j * j.transpose() + Matrix6::identity() * damping.powi(2);
        let Some(inverse) = jjt.try_inverse() else {
            break;
        };
        let mut step = j.transpose() * (inverse * error);
        let norm = step.norm();
        if norm > config.max_step {
            step *= config.max_step / norm;
        }
        for (v, dv) in q.iter_mut().zip(step.iter()) {
            *v += dv;
        }
        clamp(&mut q);
    }
    Err(IkError::Unreachable {
        position_error_mm: error.fixed_rows::<3>(0).norm() * 1000.0,
        angle_error_deg: error.fixed_rows::<3>(3).norm().to_degrees(),
        closest: q,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use rand::{RngExt, SeedableRng, rngs::StdRng};

    use crate::robot::controller::{start_joints, start_pose};

    fn down(yaw: f64) -> UnitQuaternion<f64> {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    }

    fn errors(arm: &Arm, q: &[f64; JOINTS], target: &Isometry3<f64>) -> (f64, f64) {
        let e = pose_error(target, &arm.forward(q));
        (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm())
    }

    #[test]
    fn reaches_random_reachable_poses_within_a_millimetre_and_half_a_degree() {
        let arm = Arm::xarm7(0.172);
        let mut rng = StdRng::seed_from_u64(7);
        let mut worst = (0.0f64, 0.0f64);
        for _ in 0..200 {
            // A reachable pose: the tool pose of a random configuration within the limits.
            let truth: [f64; JOINTS] = std::array::from_fn(|k| {
                let (lo, hi) = arm.limits[k];
                rng.random_range(lo.max(-2.5)..hi.min(2.5))
            });
            let target = arm.forward(&truth);
            // Started from a configuration up to 0.3 rad per joint away, as when tracking.
            let start: [f64; JOINTS] =
                std::array::from_fn(|k| truth[k] + rng.random_range(-0.3..0.3));
            let q = solve(&arm, &target, &start, &IkConfig::default()).expect("reachable pose");
            assert!(arm.within_limits(&q));
            let (p, a) = errors(&arm, &q, &target);
            worst = (worst.0.max(p), worst.1.max(a));
        }
        println!(
            "worst of 200: {:.4} mm, {:.4} degrees",
            worst.0 * 1000.0,
            worst.1.to_degrees()
        );
        assert!(worst.0 < 1e-3 && worst.1 < 0.5f64.to_radians(), "{worst:?}");
    }

    #[test]
    fn reaches_the_start_pose_and_task_poses_from_it() {
        let arm = Arm::xarm7(0.172);
        let start =
            solve(&arm, &start_pose(), &start_joints(), &IkConfig::default()).expect("start pose");
        let mut rng = StdRng::seed_from_u64(11);
        for _ in 0..100 {
            // The tasks' workspace: over the table from the rope to the clip and the container.
            let p = Vector3::new(
                rng.random_range(0.3..0.65),
                rng.random_range(-0.2..0.2),
                rng.random_range(0.02..0.3),
            );
            let target =
                Isometry3::from_parts(Translation3::from(p), down(rng.random_range(-1.0..1.0)));
            let q = solve(&arm, &target, &start, &IkConfig::default())
                .unwrap_or_else(|e| panic!("{p}: {e}"));
            let (pe, ae) = errors(&arm, &q, &target);
            assert!(
                pe < 1e-3 && ae < 0.5f64.to_radians(),
                "{p}: {pe} m, {ae} rad"
            );
        }
    }

    #[test]
    fn unreachable_and_bad_poses_are_errors() {
        let arm = Arm::xarm7(0.172);
        let far = Isometry3::translation(2.0, 0.0, 0.3);
        match solve(&arm, &far, &start_joints(), &IkConfig::default()) {
            Err(IkError::Unreachable {
                position_error_mm, ..
            }) => assert!(position_error_mm > 500.0),
            other => panic!("expected unreachable, got {other:?}"),
        }
        let nan = Isometry3::translation(f64::NAN, 0.0, 0.3);
        assert_eq!(
            solve(&arm, &nan, &start_joints(), &IkConfig::default()),
            Err(IkError::NonFiniteTarget)
        );
    }
}
