//! Self-collision: a cloth folded onto itself settles without its layers
//! passing through each other.

use deformgen::sim::body::Body;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::material::SpringParams;
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen_tests::{INTEGRATORS, cloth, run, simulator};
use glam::Vec3;

#[test]
fn folded_cloth_does_not_interpenetrate() {
    for kind in INTEGRATORS {
        let flat = cloth(0.2, [0.4, 0.0, 0.0], true);
        let material = flat.material().clone();
        // Fold the half with x > 0.4 over a 1.5 cm radius bend onto the other half, 3 cm up;
        // the folded sheet is the rest shape (a cloth that was folded and left), so the top
        // layer, held only by the bend, sags onto the bottom one.
        let radius = 0.015;
        let rest = flat.positions_in_original_order(&flat.rest_state());
        let folded: Vec<Vec3> = rest
            .iter()
            .map(|p| {
                let s = p.x - 0.4;
                if s <= 0.0 {
                    *p
                } else if s < std::f32::consts::PI * radius {
                    let angle = s / radius;
                    Vec3::new(
                        0.4 + radius * angle.sin(),
                        p.y,
                        radius * (1.0 - angle.cos()),
                    )
                } else {
                    Vec3::new(0.4 - (s - std::f32::consts::PI * radius), p.y, 2.0 * radius)
                }
            })
            .collect();
        let body =
            Body::from_rest_positions(&folded, &SpringParams::default(), material.clone()).unwrap();
        let mut state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let mut sim = simulator(kind, 2);
        run(&mut sim, &body, &mut state, &mut world, 45);
        let exclude = material.rest_exclusion_radius();
        let mut closest = f32::MAX;
        let mut stacked = 0;
        for i in 0..body.len() {
            for j in i + 1..body.len() {
                if body.rest()[i].distance(body.rest()[j]) >= exclude {
                    let d = state.x[i].distance(state.x[j]);
                    closest = closest.min(d);
                    if d < 2.0 * material.collision_dist {
                        stacked += 1;
                    }
                }
            }
        }
        // The top layer: particles that were flat and 3 cm up in the folded rest shape.
        let top_layer: Vec<usize> = (0..body.len())
            .filter(|&i| body.rest()[i].z > 2.0 * radius - 1e-4)
            .collect();
        let lowest_top = top_layer
            .iter()
            .map(|&i| state.x[i].z)
            .fold(f32::MAX, f32::min);
        println!(
            "{kind}: closest non-rest pair {closest:.5} m, {stacked} pairs in contact, lowest top-layer particle at z {lowest_top:.4}"
        );
        assert!(
            stacked > 100,
            "{kind}: the layers never met ({stacked} close pairs)"
        );
        // PhysTwin (as released) ignores pairs approaching slower than 1e-4 / distance m/s, so under
        // the weight of 1 kg particles its layers creep through each other; the default integrator
        // separates close pairs by position and keeps them apart.
        if kind == IntegratorKind::Xpbd {
            assert!(
                lowest_top > 0.0005,
                "{kind}: the top layer passed through the bottom one (z {lowest_top})"
            );
            assert!(
                closest >= 0.5 * material.collision_dist,
                "{kind}: non-rest particles {closest} m apart, under half the collision distance"
            );
        }
    }
}
