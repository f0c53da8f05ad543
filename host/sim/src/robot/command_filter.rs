//! Real2Sim-Eval's command filter: executed joint angles chase the IK
//! solution of the commanded pose by a quarter of a clipped error per frame,
//! and the gripper opening moves at a bounded rate, so executed poses lag
//! commands.

use super::kinematics::JOINTS;

/// The filter's gains and limits, per 30 Hz frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandFilter {
    /// The joint error is clipped to this norm (radians) ...
    pub max_joint_error: f64,
    /// ... and this fraction of it is applied per frame.
    pub gain: f64,
    /// The gripper opening (0 open, 1 closed) changes by at most this per frame.
    pub max_gripper_step: f64,
}

impl Default for CommandFilter {
    fn default() -> Self {
        Self {
            max_joint_error: 0.10,
            gain: 0.25,
            max_gripper_step: 2.0 / 30.0,
        }
    }
}

impl CommandFilter {
    /// The joint angles after one frame towards `target` from `current`.
    pub fn step_joints(&self, current: &[f64; JOINTS], target: &[f64; JOINTS]) -> [f64; JOINTS] {
        let error: [f64; JOINTS] = std::array::from_fn(|k| target[k] - current[k]);
        let norm = error.iter().map(|e| e * e).sum::<f64>().sqrt();
        let scale = if norm > self.max_joint_error {
            self.max_joint_error / norm
        } else {
            1.0
        };
        std::array::from_fn(|k| current[k] + self.gain * scale * error[k])
    }

    /// The gripper opening after one frame towards `commanded` from `current`.
    pub fn step_gripper(&self, current: f64, commanded: f64) -> f64 {
        current + (commanded - current).clamp(-self.max_gripper_step, self.max_gripper_step)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_errors_close_by_a_quarter_and_large_ones_by_a_clipped_quarter() {
        let filter = CommandFilter::default();
        let small = filter.step_joints(&[0.0; JOINTS], &[0.04, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert!((small[0] - 0.01).abs() < 1e-15);
        let large = filter.step_joints(&[0.0; JOINTS], &[1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let moved = (large[0].powi(2) + large[1].powi(2)).sqrt();
        assert!((moved - 0.025).abs() < 1e-12, "{moved}");
        assert!((large[0] - large[1]).abs() < 1e-15, "direction kept");
        assert!((filter.step_gripper(0.0, 1.0) - 2.0 / 30.0).abs() < 1e-15);
        assert_eq!(filter.step_gripper(0.5, 0.52), 0.52);
        assert!((filter.step_gripper(1.0, 0.0) - (1.0 - 2.0 / 30.0)).abs() < 1e-15);
    }
}
