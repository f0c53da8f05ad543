//! xArm7 forward kinematics and the geometric Jacobian, from the
//! manufacturer's modified Denavit-Hartenberg table: joint i's transform is
//! RotX(alpha_i) TransX(a_i) RotZ(theta_i) TransZ(d_i).

use nalgebra::{Isometry3, Matrix6xX, Translation3, UnitQuaternion, Vector3};
use std::f64::consts::{FRAC_PI_2, PI};

/// Number of arm joints.
pub const JOINTS: usize = 7;

/// One row of the modified D-H table (metres and radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhRow {
    /// Offset along the joint axis.
    pub d: f64,
    /// Twist about the previous x axis.
    pub alpha: f64,
    /// Offset along the previous x axis.
    pub a: f64,
}

/// The xArm7 table (physics.md), in metres.
pub const XARM7_DH: [DhRow; JOINTS] = [
    DhRow {
        d: 0.267,
        alpha: 0.0,
        a: 0.0,
    },
    DhRow {
        d: 0.0,
        alpha: -FRAC_PI_2,
        a: 0.0,
    },
    DhRow {
        d: 0.293,
        alpha: FRAC_PI_2,
        a: 0.0,
    },
    DhRow {
        d: 0.0,
        alpha: FRAC_PI_2,
        a: 0.0525,
    },
    DhRow {
        d: 0.3425,
        alpha: FRAC_PI_2,
        a: 0.0775,
    },
    DhRow {
        d: 0.0,
        alpha: FRAC_PI_2,
        a: 0.0,
    },
    DhRow {
        d: 0.097,
        alpha: -FRAC_PI_2,
        a: 0.076,
    },
];

/// Joint limits of the xArm7 (radians), low and high, in the sign
/// convention of the D-H table above (the manufacturer's). physics.md lists
/// joints 2, 4 and 6 from a model of opposite sign; mirrored, they are these,
/// and with them the start pose of Real2Sim-Eval sits well inside the limits
/// (joints 2, 4, 6 near -0.7, 1.1, 1.8), where the mirrored list puts joint
/// 6 against its stop.
pub const XARM7_LIMITS: [(f64, f64); JOINTS] = [
    (-2.0 * PI, 2.0 * PI),
    (-2.0595, 2.0944),
    (-2.0 * PI, 2.0 * PI),
    (-0.1920, 3.9270),
    (-2.0 * PI, 2.0 * PI),
    (-1.6930, PI),
    (-2.0 * PI, 2.0 * PI),
];

/// An arm: its D-H table, joint limits and the tool (gripper) offset along
/// the flange's z axis.
#[derive(Clone, Debug, PartialEq)]
pub struct Arm {
    /// The modified D-H table.
    pub dh: [DhRow; JOINTS],
    /// Joint limits (low, high), radians.
    pub limits: [(f64, f64); JOINTS],
    /// Distance from the flange to the tool centre point along the flange's z (metres).
    pub tool_offset: f64,
}

impl Arm {
    /// The xArm7 with a gripper whose tool centre point is `tool_offset` metres past the flange.
    pub fn xarm7(tool_offset: f64) -> Self {
        Self {
            dh: XARM7_DH,
            limits: XARM7_LIMITS,
            tool_offset,
        }
    }

    /// The frame of every joint (its z axis is the joint axis) and, last, the tool frame.
    pub fn frames(&self, q: &[f64; JOINTS]) -> [Isometry3<f64>; JOINTS + 1] {
        let mut frames = [Isometry3::identity(); JOINTS + 1];
        let mut pose = Isometry3::identity();
        for (k, (row, &theta)) in self.dh.iter().zip(q).enumerate() {
            let twist = Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), row.alpha),
            );
            let link = Isometry3::from_parts(
                Translation3::new(row.a, 0.0, 0.0),
                UnitQuaternion::identity(),
            );
            let turn = Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta),
            );
            let lift = Isometry3::from_parts(
                Translation3::new(0.0, 0.0, row.d),
                UnitQuaternion::identity(),
            );
            // The joint rotates about the z axis of the frame after the twist and link offset.
            frames[k] = pose * twist * link;
            pose = frames[k] * turn * lift;
        }
        frames[JOINTS] = pose
            * Isometry3::from_parts(
                Translation3::new(0.0, 0.0, self.tool_offset),
                UnitQuaternion::identity(),
            );
        frames
    }

    /// The tool pose in the base frame.
    pub fn forward(&self, q: &[f64; JOINTS]) -> Isometry3<f64> {
        self.frames(q)[JOINTS]
    }

    /// The tool pose and the 6 x 7 geometric Jacobian (linear rows, then angular).
    pub fn jacobian(&self, q: &[f64; JOINTS]) -> (Isometry3<f64>, Matrix6xX<f64>) {
        let frames = self.frames(q);
        let tool = frames[JOINTS];
        let mut j = Matrix6xX::zeros(JOINTS);
        for (k, frame) in frames[..JOINTS].iter().enumerate() {
            let axis = frame.rotation * Vector3::z();
            let lever = tool.translation.vector - frame.translation.vector;
            j.fixed_view_mut::<3, 1>(0, k)
                .copy_from(&axis.cross(&lever));
            j.fixed_view_mut::<3, 1>(3, k).copy_from(&axis);
        }
        (tool, j)
    }

    /// Whether `q` is within the joint limits.
    pub fn within_limits(&self, q: &[f64; JOINTS]) -> bool {
        q.iter()
            .zip(&self.limits)
            .all(|(v, (lo, hi))| (lo..=hi).contains(&v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flange_at_zero_angles_matches_the_published_table() {
        let arm = Arm::xarm7(0.0);
        let flange = arm.forward(&[0.0; JOINTS]);
        let p = flange.translation.vector * 1000.0;
        assert!((p - Vector3::new(206.0, 0.0, 120.5)).norm() < 1e-9, "{p}");
        let z = flange.rotation * Vector3::z();
        assert!((z - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12, "{z}");
        // The tool offset goes along the flange's z: down, at zero angles.
        let tool = Arm::xarm7(0.1).forward(&[0.0; JOINTS]).translation.vector;
        assert!((tool.z - (0.1205 - 0.1)).abs() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let arm = Arm::xarm7(0.17);
        let q = [0.3, -0.4, 0.2, -1.1, 0.5, 0.9, -0.3];
        let (tool, j) = arm.jacobian(&q);
        for k in 0..JOINTS {
            let mut dq = q;
            dq[k] += 1e-7;
            let moved = arm.forward(&dq);
            let linear = (moved.translation.vector - tool.translation.vector) / 1e-7;
            let angular = (moved.rotation * tool.rotation.inverse()).scaled_axis() / 1e-7;
            assert!(
                (linear - j.fixed_view::<3, 1>(0, k)).norm() < 1e-5,
                "joint {k} linear"
            );
            assert!(
                (angular - j.fixed_view::<3, 1>(3, k)).norm() < 1e-5,
                "joint {k} angular"
            );
        }
    }
}
