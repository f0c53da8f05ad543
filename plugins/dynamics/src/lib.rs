//! The paper's dynamics augmentation (DG): with the object grasped, a random
//! walk of the gripper, one step per frame: with probability `p_rot` a turn
//! of +-`theta_deg` about the gripper's own z axis, otherwise a translation
//! of a size drawn from `sizes` along one of world +-x, +-y. Then the
//! gripper opens over `release_frames` and rests for `settle_after` and
//! `hold_frames` frames. The host executes the plan in the simulator, so
//! the new state is whatever the physics makes of it.

use deformgen_ipc_schemas::export_perturb_plugin;
use deformgen_ipc_schemas::plugin::abi::PlanStep;
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;

/// The task's augmentation parameters this plugin reads.
#[derive(Debug, Default, Deserialize)]
struct Walk {
    steps: usize,
    sizes: Vec<f32>,
    theta_deg: f32,
    p_rot: f32,
    release_frames: usize,
    settle_after: usize,
    hold_frames: usize,
}

/// The longest plan (frames, an hour at 30 Hz): the plan is allocated,
/// and executed by the host, frame by frame.
const MAX_FRAMES: usize = 108_000;

/// The plugin.
#[derive(Default)]
pub struct Dynamics;

impl Dynamics {
    fn plan(walk: &Walk, seed: u64) -> Result<Vec<PlanStep>, String> {
        if walk.sizes.is_empty() {
            return Err("augmentation.sizes is empty".into());
        }
        let frames = [walk.release_frames, walk.settle_after, walk.hold_frames]
            .into_iter()
            .try_fold(walk.steps, usize::checked_add)
            .filter(|&n| n <= MAX_FRAMES)
            .ok_or_else(|| {
                format!(
                    "augmentation.steps, release_frames, settle_after and hold_frames add up to more than {MAX_FRAMES} frames"
                )
            })?;
        let mut rng = StdRng::seed_from_u64(seed);
        let still = |gripper| PlanStep {
            translation: [0.0; 3],
            yaw: 0.0,
            gripper,
        };
        let mut plan = Vec::with_capacity(frames);
        for _ in 0..walk.steps {
            let mut step = still(1.0);
            if rng.random::<f32>() < walk.p_rot {
                let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                step.yaw = sign * walk.theta_deg.to_radians();
            } else {
                let size = walk.sizes[rng.random_range(0..walk.sizes.len())];
                let direction = rng.random_range(0..4usize);
                let (axis, sign) = (direction / 2, if direction % 2 == 0 { 1.0 } else { -1.0 });
                step.translation[axis] = sign * size;
            }
            plan.push(step);
        }
        for k in 0..walk.release_frames {
            plan.push(still(1.0 - (k + 1) as f32 / walk.release_frames as f32));
        }
        let rest = if walk.release_frames > 0 { 0.0 } else { 1.0 };
        plan.extend((0..walk.settle_after + walk.hold_frames).map(|_| still(rest)));
        Ok(plan)
    }
}

impl Perturb for Dynamics {
    const NAME: &'static str = "dynamics";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        _out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String> {
        let walk = input.augmentation::<Walk>()?;
        Ok(Perturbation::Plan(Self::plan(&walk, input.seed)?))
    }
}

export_perturb_plugin!(Dynamics);

#[cfg(test)]
mod tests {
    use super::*;

    fn walk() -> Walk {
        Walk {
            steps: 180,
            sizes: vec![0.012, 0.006, 0.003],
            theta_deg: 6.0,
            p_rot: 0.45,
            release_frames: 12,
            settle_after: 40,
            hold_frames: 30,
        }
    }

    #[test]
    fn the_walk_has_the_paper_steps_and_a_release() {
        let plan = Dynamics::plan(&walk(), 1600).unwrap();
        assert_eq!(plan.len(), 180 + 12 + 70);
        let turns = plan[..180].iter().filter(|s| s.yaw != 0.0).count();
        assert!((50..110).contains(&turns), "{turns} turns of 180 at p 0.45");
        for s in &plan[..180] {
            let moved = s.translation.iter().filter(|t| **t != 0.0).count();
            assert!(moved + usize::from(s.yaw != 0.0) == 1 && s.translation[2] == 0.0);
            assert!(s.yaw == 0.0 || (s.yaw.abs() - 6f32.to_radians()).abs() < 1e-6);
        }
        assert_eq!(plan[191].gripper, 0.0);
        assert!(plan[185].gripper > 0.0 && plan[185].gripper < 1.0);
        assert_eq!(plan, Dynamics::plan(&walk(), 1600).unwrap());
        assert_ne!(plan, Dynamics::plan(&walk(), 1601).unwrap());
    }

    #[test]
    fn a_walk_longer_than_an_hour_is_refused_before_anything_is_allocated() {
        for steps in [MAX_FRAMES, usize::MAX] {
            let long = Walk { steps, ..walk() };
            let err = Dynamics::plan(&long, 1).unwrap_err();
            assert!(err.contains("more than 108000 frames"), "{err}");
        }
    }
}
