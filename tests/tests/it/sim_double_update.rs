//! The released double position update (`phystwin-double`), measured
//! against PhysTwin: with a robot mesh present a falling body covers twice
//! the distance; without one the two are the same; a body at rest on the
//! table keeps its shape.

use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::material::ContactMaterial;
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen_tests::{run, simulator};
use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;

/// The mean height lost by a small rope dropped from 0.3 m over `frames`
/// frames, with or without a finger-like box far from it.
fn fall(kind: IntegratorKind, with_mesh: bool, frames: usize) -> f32 {
    let body = deformgen_tests::rope(0.05, [0.4, 0.0, 0.3]);
    let mut state = body.rest_state();
    let mut world = RigidWorld::new(&TableSpec::default());
    if with_mesh {
        world
            .add_kinematic(
                "finger",
                SharedShape::cuboid(0.01, 0.0025, 0.02),
                Pose::from_translation(Vec3::new(-0.3, 0.0, 0.3)),
                ContactMaterial::FINGER,
            )
            .unwrap();
    }
    let height = |x: &[Vec3]| x.iter().map(|p| p.z).sum::<f32>() / x.len() as f32;
    let before = height(&state.x);
    let mut sim = simulator(kind, 1);
    run(&mut sim, &body, &mut state, &mut world, frames);
    before - height(&state.x)
}

#[test]
fn with_a_robot_mesh_present_the_double_update_falls_twice_as_far() {
    let frames = 4;
    let once = fall(IntegratorKind::Phystwin, true, frames);
    let twice = fall(IntegratorKind::PhystwinDouble, true, frames);
    let alone = fall(IntegratorKind::PhystwinDouble, false, frames);
    let ratio = twice / once;
    println!(
        "fall over {frames} frames: {once:.5} m once, {twice:.5} m twice ({ratio:.3}x), {alone:.5} m without a mesh"
    );
    assert!((ratio - 2.0).abs() < 0.05, "{ratio}");
    assert!(
        (alone - once).abs() < 1e-4 * once.max(1e-3),
        "{alone} {once}"
    );
}
