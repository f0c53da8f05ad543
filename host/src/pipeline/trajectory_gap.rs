//! How far apart two warps put the tool on the same state, phase by
//! phase: the distance between their commanded positions and the angle
//! between their commanded rotations, beside how far the first warp moved
//! the tool from the source demonstration. Two warping variants that give
//! the same data show a gap far under their shift from the source.

use deformgen_warp_math::Pose;
use serde::Serialize;

use crate::analysis::coverage::median;
use crate::episode::demo::grasp_frame;
use crate::pipeline::synthesis::{Phases, resample};

/// The phases of a warped trajectory, in order, with their names.
const PHASE_NAMES: [&str; 4] = ["approach", "grasp", "rotate", "manipulation"];

/// The gap between two trajectories over one phase.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PhaseGap {
    /// The phase.
    pub phase: &'static str,
    /// Mean distance between the two commanded positions (metres).
    pub mean_gap_m: f64,
    /// Largest distance between them (metres).
    pub max_gap_m: f64,
    /// Largest angle between the two commanded rotations (degrees).
    pub max_angle_deg: f64,
    /// Mean distance of the first trajectory from the source
    /// demonstration's (metres), where the two share a time base: the
    /// grasp (against the demonstration's grasp pose) and the
    /// manipulation (against its resampled frames); none elsewhere.
    pub mean_shift_m: Option<f64>,
}

/// The poses of `frames`, or which frame is not one.
fn poses(name: &str, frames: &[[f32; 8]]) -> Result<Vec<Pose>, String> {
    frames
        .iter()
        .enumerate()
        .map(|(t, c)| Pose::from_command(c).map_err(|e| format!("the {name}, frame {t}: {e}")))
        .collect()
}

/// The angle between two poses' rotations (degrees), from their unit
/// quaternions q and p (p on q's side) as 4 atan2(|q - p|, |q + p|):
/// stable near zero, and exactly zero for equal rotations.
fn angle_deg(a: &Pose, b: &Pose) -> f64 {
    let (q, mut p) = (a.rotation.coords, b.rotation.coords);
    if q.dot(&p) < 0.0 {
        p = -p;
    }
    (4.0 * (q - p).norm().atan2((q + p).norm())).to_degrees()
}

/// The gap between warped trajectories `a` and `b` on each phase of
/// `phases` (both must have `phases.end` frames), and `a`'s shift from
/// the source demonstration `demo` (its commands, not resampled).
pub fn phase_gaps(
    a: &[[f32; 8]],
    b: &[[f32; 8]],
    demo: &[[f32; 8]],
    phases: &Phases,
) -> Result<Vec<PhaseGap>, String> {
    for (name, frames) in [("first", a), ("second", b)] {
        if frames.len() != phases.end {
            return Err(format!(
                "the {name} trajectory has {} frames where its phases end at {}",
                frames.len(),
                phases.end
            ));
        }
    }
    let starts = [
        phases.approach,
        phases.grasp,
        phases.rotate,
        phases.manipulation,
        phases.end,
    ];
    if starts.windows(2).any(|w| w[0] > w[1]) {
        return Err(format!("the phases {phases:?} are not in order"));
    }
    let grasp = grasp_frame(demo).ok_or("the source demonstration never closes its gripper")?;
    let (a, b) = (
        poses("first trajectory", a)?,
        poses("second trajectory", b)?,
    );
    let at_grasp = poses("source demonstration", &demo[grasp..=grasp])?[0];
    let manipulation = poses(
        "resampled source demonstration",
        &resample(&demo[grasp..], phases.end - phases.manipulation),
    )?;
    // The source position each phase's frame `t` compares with, if any.
    let reference = |phase: &str, t: usize| match phase {
        "grasp" => Some(at_grasp.position),
        "manipulation" => Some(manipulation[t - phases.manipulation].position),
        _ => None,
    };
    Ok(PHASE_NAMES
        .iter()
        .zip(starts.windows(2))
        .filter(|(_, w)| w[0] < w[1])
        .map(|(&phase, w)| {
            let frames = w[0]..w[1];
            let n = frames.len() as f64;
            let (mut sum, mut max_gap, mut max_angle, mut shift) = (0.0, 0.0f64, 0.0f64, 0.0);
            for t in frames.clone() {
                let distance = (a[t].position - b[t].position).norm();
                sum += distance;
                max_gap = max_gap.max(distance);
                max_angle = max_angle.max(angle_deg(&a[t], &b[t]));
                shift += reference(phase, t).map_or(0.0, |p| (a[t].position - p).norm());
            }
            PhaseGap {
                phase,
                mean_gap_m: sum / n,
                max_gap_m: max_gap,
                max_angle_deg: max_angle,
                mean_shift_m: reference(phase, w[0]).map(|_| shift / n),
            }
        })
        .collect())
}

/// The medians over states of each phase's gaps.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GapSummary {
    /// States compared.
    pub states: usize,
    /// Per phase, each quantity's median over the states.
    pub phases: Vec<PhaseGap>,
}

/// The medians of `per_state` (each state's [`phase_gaps`]) phase by phase.
pub fn summarise(per_state: &[Vec<PhaseGap>]) -> GapSummary {
    let phases = PHASE_NAMES
        .iter()
        .filter_map(|&phase| {
            let gaps: Vec<&PhaseGap> = per_state
                .iter()
                .filter_map(|s| s.iter().find(|g| g.phase == phase))
                .collect();
            if gaps.is_empty() {
                return None;
            }
            let of = |f: fn(&PhaseGap) -> f64| median(gaps.iter().map(|g| f(g)).collect());
            Some(PhaseGap {
                phase,
                mean_gap_m: of(|g| g.mean_gap_m),
                max_gap_m: of(|g| g.max_gap_m),
                max_angle_deg: of(|g| g.max_angle_deg),
                mean_shift_m: gaps
                    .iter()
                    .map(|g| g.mean_shift_m)
                    .collect::<Option<Vec<f64>>>()
                    .map(median),
            })
        })
        .collect();
    GapSummary {
        states: per_state.len(),
        phases,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PHASES: Phases = Phases {
        approach: 0,
        grasp: 2,
        rotate: 3,
        manipulation: 3,
        end: 6,
    };

    fn pose(x: f32, yaw_deg: f32, gripper: f32) -> [f32; 8] {
        let (s, c) = (0.5 * yaw_deg.to_radians()).sin_cos();
        [x, 0.0, 0.3, c, 0.0, 0.0, s, gripper]
    }

    /// A demonstration at x = 0 that closes its gripper at frame 2 and
    /// stays closed for 3 frames.
    fn demo() -> Vec<[f32; 8]> {
        [0.0, 0.0, 1.0, 1.0, 1.0]
            .map(|g| pose(0.0, 0.0, g))
            .to_vec()
    }

    #[test]
    fn gaps_and_shifts_are_measured_per_phase() {
        let a: Vec<[f32; 8]> = (0..6).map(|_| pose(0.1, 0.0, 1.0)).collect();
        // The second trajectory 1 cm off in the approach, turned 10 degrees
        // at one frame of the manipulation.
        let b: Vec<[f32; 8]> = (0..6)
            .map(|t| match t {
                0 | 1 => pose(0.11, 0.0, 1.0),
                4 => pose(0.1, 10.0, 1.0),
                _ => pose(0.1, 0.0, 1.0),
            })
            .collect();
        let gaps = phase_gaps(&a, &b, &demo(), &PHASES).unwrap();
        let names: Vec<&str> = gaps.iter().map(|g| g.phase).collect();
        assert_eq!(
            names,
            ["approach", "grasp", "manipulation"],
            "empty rotate left out"
        );
        assert!((gaps[0].mean_gap_m - 0.01).abs() < 1e-6, "{gaps:?}");
        assert!(gaps[1].max_gap_m < 1e-7 && gaps[2].max_gap_m < 1e-7);
        assert!((gaps[2].max_angle_deg - 10.0).abs() < 1e-3, "{gaps:?}");
        assert!(gaps[0].max_angle_deg < 1e-3);
        assert_eq!(
            gaps[0].mean_shift_m, None,
            "the approach has no source frames"
        );
        for g in &gaps[1..] {
            assert!((g.mean_shift_m.unwrap() - 0.1).abs() < 1e-6, "{g:?}");
        }
        let summary = summarise(&[gaps.clone(), gaps]);
        assert_eq!(summary.states, 2);
        assert!((summary.phases[2].max_angle_deg - 10.0).abs() < 1e-3);
        assert!((summary.phases[2].mean_shift_m.unwrap() - 0.1).abs() < 1e-6);
    }

    #[test]
    fn trajectories_of_other_lengths_or_a_demo_without_a_grasp_are_refused() {
        let a = vec![pose(0.0, 0.0, 1.0); 6];
        let short = vec![pose(0.0, 0.0, 1.0); 5];
        let message = phase_gaps(&a, &short, &demo(), &PHASES).unwrap_err();
        assert!(
            message.contains("second trajectory has 5 frames"),
            "{message}"
        );
        let open = vec![pose(0.0, 0.0, 0.0); 5];
        let message = phase_gaps(&a, &a, &open, &PHASES).unwrap_err();
        assert!(message.contains("never closes"), "{message}");
    }
}
