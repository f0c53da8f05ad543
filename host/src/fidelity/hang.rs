//! The hang scene: the object pinned at the low end of its longest
//! horizontal axis, held high above the table, swinging down and coming to
//! rest under its own weight.

use glam::Vec3;

use super::geometry::Frame;
use super::measure::{Bound, Measure};
use super::scene::{FidelityError, simulate};
use crate::analysis::strain::Strains;
use crate::sim::body::Body;
use crate::sim::rigid_world::{RigidWorld, TableSpec};
use crate::sim::simulator::SimulatorConfig;

/// Frames simulated: 5 s, long enough for PhysTwin's drag to settle the swing.
const FRAMES: usize = 150;
/// Particles this close to the object's end are pinned (metres).
const PIN_BAND: f32 = 0.004;

/// What the hang gives.
pub struct Hung {
    /// Spring strains at rest.
    pub strains: Strains,
    /// The farthest particle's distance from the pinned end (metres).
    pub reach: f64,
}

/// Hangs `body` for [`FRAMES`] frames with `config`.
pub fn run(body: &Body, config: SimulatorConfig) -> Result<Hung, FidelityError> {
    let frame = Frame::of(body.rest());
    let lift = Vec3::Z * (frame.length() + 0.1 - frame.low.z);
    let rest_in_order = body.positions_in_original_order(&body.rest_state());
    let pinned: Vec<u32> = (0..body.len() as u32)
        .filter(|&i| frame.along(rest_in_order[i as usize]) < frame.start() + PIN_BAND)
        .collect();
    let mut body = body.clone();
    body.pin(&pinned).map_err(|e| FidelityError::Scene {
        scene: "hang",
        why: e.to_string(),
    })?;
    let mut state = body.rest_state();
    state.x.iter_mut().for_each(|p| *p += lift);
    let anchor = pinned
        .iter()
        .map(|&i| rest_in_order[i as usize] + lift)
        .sum::<Vec3>()
        / pinned.len().max(1) as f32;
    let mut world = RigidWorld::new(&TableSpec::default());
    simulate(
        "hang",
        config,
        &body,
        &mut state,
        &mut world,
        FRAMES,
        |_, _| {},
        |_, _| {},
    )?;
    let reach = state
        .x
        .iter()
        .map(|p| p.distance(anchor))
        .fold(0.0f32, f32::max);
    Ok(Hung {
        strains: Strains::of(&body, &state),
        reach: reach as f64,
    })
}

/// The measures of issue 14: the largest and the p99 strain within 25 %, the reach within 2 %.
pub fn compare(candidate: &Hung, reference: &Hung) -> Vec<Measure> {
    vec![
        Measure::new(
            "max strain at rest",
            candidate.strains.max as f64,
            reference.strains.max as f64,
            Bound::Relative(0.25),
        ),
        Measure::new(
            "p99 strain at rest",
            candidate.strains.p99 as f64,
            reference.strains.p99 as f64,
            Bound::Relative(0.25),
        ),
        Measure::new(
            "reach (m)",
            candidate.reach,
            reference.reach,
            Bound::Relative(0.02),
        ),
    ]
}
