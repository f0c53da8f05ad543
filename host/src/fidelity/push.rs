//! The push scene of the physics benchmark: a box sweeping through the
//! object on the table at 0.1 m/s for 60 frames; the final states compared.

use glam::Vec3;

use super::measure::Measure;
use super::scene::{FidelityError, check_finite};
use crate::analysis::chamfer::chamfer_distance;
use crate::sim::body::Body;
use crate::sim::push_scene::PushScene;
use crate::sim::simulator::{Simulator, SimulatorConfig};

/// Frames simulated.
const FRAMES: usize = 60;

/// Pushes `body` with `config`; returns the final positions.
pub fn run(body: &Body, config: SimulatorConfig) -> Result<Vec<Vec3>, FidelityError> {
    let mut scene = PushScene::new(body.clone(), 0.1).map_err(|e| FidelityError::Scene {
        scene: "push",
        why: e.to_string(),
    })?;
    let mut sim = Simulator::new(config)?;
    for frame in 0..FRAMES {
        scene.advance(&mut sim);
        check_finite("push", config, frame, &scene.state)?;
    }
    Ok(scene.state.x)
}

/// Chamfer distance of the final states, at most 3 % of the extent.
pub fn compare(candidate: &[Vec3], reference: &[Vec3], extent: f64) -> Vec<Measure> {
    vec![Measure::of_extent(
        "final Chamfer distance (m)",
        chamfer_distance(candidate, reference) as f64,
        extent,
        0.03,
    )]
}
