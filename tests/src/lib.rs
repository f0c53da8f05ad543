//! Shared helpers of the end-to-end tests: small objects and scenes, and
//! measures of a state.

use deformgen::sim::body::{Body, ParticleState};
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::material::{Material, SpringParams};
use deformgen::sim::rigid_world::RigidWorld;
use deformgen::sim::shape::{Placement, ShapeSpec};
use deformgen::sim::simd::SimdLevel;
use deformgen::sim::simulator::{Simulator, SimulatorConfig};
use glam::Vec3;

/// Both integrators.
pub const INTEGRATORS: [IntegratorKind; 2] = [IntegratorKind::Xpbd, IntegratorKind::Phystwin];

/// A body of `shape` placed at `position`, with default springs.
pub fn body(shape: ShapeSpec, position: [f32; 3], material: Material) -> Body {
    let placement = Placement {
        position,
        ..Placement::default()
    };
    let points = shape.sample(&placement).expect("test shapes are valid");
    Body::from_rest_positions(&points, &SpringParams::default(), material)
        .expect("test bodies are valid")
}

/// A rope along x of `length` metres, 2 cm thick, at `position`.
pub fn rope(length: f32, position: [f32; 3]) -> Body {
    body(
        ShapeSpec::Rope {
            length,
            radius: 0.01,
            spacing: 0.005,
        },
        position,
        Material::default(),
    )
}

/// A square cloth of `side` metres on a 6 mm grid, at `position`.
pub fn cloth(side: f32, position: [f32; 3], self_collision: bool) -> Body {
    let material = Material {
        self_collision,
        ..Material::default()
    };
    body(
        ShapeSpec::Cloth {
            width: side,
            depth: side,
            spacing: 0.006,
        },
        position,
        material,
    )
}

/// A simulator with the integrator's default sub-steps.
pub fn simulator(kind: IntegratorKind, threads: usize) -> Simulator {
    Simulator::new(SimulatorConfig::new(kind, threads)).expect("valid simulator config")
}

/// A simulator whose kernels run at SIMD level `simd` (one this CPU has).
pub fn simulator_at(kind: IntegratorKind, threads: usize, simd: SimdLevel) -> Simulator {
    Simulator::new(SimulatorConfig {
        simd: Some(simd),
        ..SimulatorConfig::new(kind, threads)
    })
    .expect("valid simulator config")
}

/// Runs `frames` frames.
pub fn run(
    sim: &mut Simulator,
    body: &Body,
    state: &mut ParticleState,
    world: &mut RigidWorld,
    frames: usize,
) {
    for frame in 0..frames {
        sim.step(body, state, world);
        assert!(
            state.is_finite(),
            "{} diverged at frame {frame}",
            sim.kind()
        );
    }
}

/// Largest spring strain |L / L0 - 1|.
pub fn max_strain(body: &Body, state: &ParticleState) -> f32 {
    deformgen::analysis::strain::Strains::of(body, state).max
}

/// Mean of the positions of particles `indices` (storage order).
pub fn centroid(state: &ParticleState, indices: &[usize]) -> Vec3 {
    indices.iter().map(|&i| state.x[i]).sum::<Vec3>() / indices.len() as f32
}

/// Runs the push scene for `frames` frames.
pub fn run_scene(
    scene: &mut deformgen::sim::push_scene::PushScene,
    sim: &mut Simulator,
    frames: usize,
) {
    for frame in 0..frames {
        scene.advance(sim);
        assert!(
            scene.state.is_finite(),
            "{} diverged at frame {frame}",
            sim.kind()
        );
    }
}
