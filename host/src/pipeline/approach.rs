//! The approach to a grasp: the poses from where the arm is to the grasp
//! pose, straight or ending in a descent from above.

use deformgen_warp_math::{Pose, slerp};

/// The end of an approach: straight down onto the grasp pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Descent {
    /// Height above the grasp pose where it starts (m).
    pub height: f64,
    /// Its frames, the approach's last.
    pub frames: usize,
}

/// The `frames` poses of an approach from `start` to `grasp` (the last one
/// `grasp`): position interpolated and rotation by SLERP on a straight
/// line, or, with a `descent`, on the line to the pose `descent.height`
/// above the grasp, reached with the grasp rotation, then straight down.
pub fn approach(start: Pose, grasp: Pose, frames: usize, descent: Option<Descent>) -> Vec<Pose> {
    let (above, travel) = match descent {
        Some(d) if d.frames < frames => (
            Pose {
                position: grasp.position + nalgebra::Vector3::z() * d.height,
                rotation: grasp.rotation,
            },
            frames - d.frames,
        ),
        _ => (grasp, frames),
    };
    (0..frames)
        .map(|i| match i < travel {
            true => between(&start, &above, (i + 1) as f64 / travel as f64),
            false => between(
                &above,
                &grasp,
                (i + 1 - travel) as f64 / (frames - travel) as f64,
            ),
        })
        .collect()
}

/// The pose a fraction `t` of the way from `from` to `to`: position
/// interpolated, rotation by SLERP.
fn between(from: &Pose, to: &Pose, t: f64) -> Pose {
    Pose {
        position: from.position + (to.position - from.position) * t,
        rotation: slerp(&from.rotation, &to.rotation, t),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_approach_descends_onto_the_grasp_or_runs_straight_to_it() {
        use nalgebra::{UnitQuaternion, Vector3};
        let start = Pose {
            position: Vector3::new(0.25, 0.0, 0.23),
            rotation: UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        };
        let grasp = Pose {
            position: Vector3::new(0.6, -0.2, 0.05),
            rotation: UnitQuaternion::from_euler_angles(std::f64::consts::PI, 0.0, 0.8),
        };
        let descent = Descent {
            height: 0.08,
            frames: 40,
        };
        let poses = approach(start, grasp, 120, Some(descent));
        let at = |a: &Pose, b: &Pose| {
            (a.position - b.position).norm() < 1e-12 && a.rotation.angle_to(&b.rotation) < 1e-9
        };
        assert_eq!(poses.len(), 120);
        assert!(at(&poses[119], &grasp));
        // Above the grasp with its rotation when the descent starts, then
        // straight down, never below the grasp.
        let above = &poses[79];
        assert!((above.position - (grasp.position + Vector3::z() * 0.08)).norm() < 1e-12);
        assert!(above.rotation.angle_to(&grasp.rotation) < 1e-9);
        for pose in &poses[80..] {
            assert!((pose.position.xy() - grasp.position.xy()).norm() < 1e-12);
            assert!(pose.position.z >= grasp.position.z - 1e-12);
            assert!(pose.rotation.angle_to(&grasp.rotation) < 1e-9);
        }
        assert!(
            poses[80..]
                .windows(2)
                .all(|w| w[1].position.z < w[0].position.z)
        );
        // Without a descent (or one as long as the approach): the straight line.
        for line in [
            approach(start, grasp, 120, None),
            approach(start, grasp, 40, Some(descent)),
        ] {
            let n = line.len();
            assert!(at(&line[n - 1], &grasp));
            let half = &line[n / 2 - 1];
            let midpoint = (start.position + grasp.position) / 2.0;
            assert!((half.position - midpoint).norm() < 1e-12);
        }
    }
}
