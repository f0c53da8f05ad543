//! The drop scene: the object tilted 20 degrees about its cross axis, its
//! lowest point 5 cm above the table, falling for 30 frames. The two
//! integrators are compared particle by particle at every frame.

use glam::{Quat, Vec3};

use super::geometry::Frame;
use super::measure::Measure;
use super::scene::{FidelityError, simulate};
use crate::sim::body::{Body, ParticleState};
use crate::sim::rigid_world::{RigidWorld, TableSpec};
use crate::sim::simulator::SimulatorConfig;

/// Frames simulated.
const FRAMES: usize = 30;
/// The tilt about the cross axis (degrees).
const TILT_DEG: f32 = 20.0;
/// Height of the lowest particle at the start (metres).
const HEIGHT: f32 = 0.05;

/// Positions after every frame, in the body's storage order.
pub type Fall = Vec<Vec<Vec3>>;

/// Drops `body` with `config`.
pub fn run(body: &Body, config: SimulatorConfig) -> Result<Fall, FidelityError> {
    let frame = Frame::of(body.rest());
    let tilt = Quat::from_axis_angle(frame.cross, TILT_DEG.to_radians());
    let centre = frame.centre();
    let mut state = body.rest_state();
    state
        .x
        .iter_mut()
        .for_each(|p| *p = centre + tilt * (*p - centre));
    let lowest = state.x.iter().map(|p| p.z).fold(f32::MAX, f32::min);
    state.x.iter_mut().for_each(|p| p.z += HEIGHT - lowest);
    let mut world = RigidWorld::new(&TableSpec::default());
    let mut fall = Vec::with_capacity(FRAMES);
    let watch = |_: usize, s: &ParticleState| fall.push(s.x.clone());
    simulate(
        "drop",
        config,
        body,
        &mut state,
        &mut world,
        FRAMES,
        |_, _| {},
        watch,
    )?;
    Ok(fall)
}

/// The worst frame's mean particle deviation, at most 2 % of the extent.
pub fn compare(candidate: &Fall, reference: &Fall, extent: f64) -> Vec<Measure> {
    let worst = candidate
        .iter()
        .zip(reference)
        .map(|(c, r)| {
            c.iter()
                .zip(r)
                .map(|(a, b)| a.distance(*b) as f64)
                .sum::<f64>()
                / c.len().max(1) as f64
        })
        .fold(0.0, f64::max);
    vec![Measure::of_extent(
        "worst frame's mean particle deviation (m)",
        worst,
        extent,
        0.02,
    )]
}
