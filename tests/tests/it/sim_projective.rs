//! The `pd` integrator's global spring solve: a chain pinned at its top
//! hangs with every spring stretched by the weight below it (the static
//! equilibrium, T = n m g and strain T / Y), where one Gauss-Seidel sweep
//! per sub-step (`xpbd`) leaves it several times longer.

use deformgen::sim::body::Body;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::material::{Material, SpringParams};
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen_tests::{run, simulator};
use glam::Vec3;

/// Particles of the chain, 5 mm apart.
const LINKS: usize = 40;
const SPACING: f32 = 0.005;

/// Each spring's strain at rest, top first, after hanging `frames` frames with `kind`.
fn hang(kind: IntegratorKind, frames: usize) -> (Vec<f32>, f32) {
    let rest: Vec<Vec3> = (0..LINKS)
        .map(|i| Vec3::new(0.4, 0.0, 0.5 - SPACING * i as f32))
        .collect();
    // Nearest neighbours only: one spring per link.
    let springs = SpringParams {
        radius: 1.2 * SPACING,
        max_neighbours: 3,
        ..SpringParams::default()
    };
    let mut body = Body::from_rest_positions(&rest, &springs, Material::default()).unwrap();
    body.pin(&[0]).unwrap();
    let mut state = body.rest_state();
    let mut world = RigidWorld::new(&TableSpec::default());
    let mut sim = simulator(kind, 1);
    run(&mut sim, &body, &mut state, &mut world, frames);
    let positions = body.positions_in_original_order(&state);
    let strains = positions
        .windows(2)
        .map(|w| w[0].distance(w[1]) / SPACING - 1.0)
        .collect();
    (strains, springs.stiffness)
}

#[test]
fn a_hanging_chain_sits_at_its_static_equilibrium() {
    let (strains, stiffness) = hang(IntegratorKind::Pd, 120);
    for (k, strain) in strains.iter().enumerate() {
        // Spring k carries the particles below it, each 1 kg.
        let below = (LINKS - 1 - k) as f32;
        let expected = below * 9.8 / stiffness;
        assert!(
            (strain - expected).abs() < 0.02 * expected + 1e-5,
            "spring {k}: strain {strain}, the weight below it gives {expected}"
        );
    }
    let (xpbd, _) = hang(IntegratorKind::Xpbd, 120);
    println!(
        "top spring's strain: pd {:.5}, xpbd {:.5}, static {:.5}",
        strains[0],
        xpbd[0],
        (LINKS - 1) as f32 * 9.8 / stiffness
    );
    assert!(
        xpbd[0] > 2.0 * strains[0],
        "xpbd's top spring ({}) is expected to be softer than pd's ({})",
        xpbd[0],
        strains[0]
    );
}
