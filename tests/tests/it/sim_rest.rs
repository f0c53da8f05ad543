//! Bodies come to rest: a pinned rope hangs, a dropped cloth lies on the
//! table, a rope pushed against a fixture stays outside it.

use deformgen::sim::fixture::FixtureSpec;
use deformgen::sim::material::ContactMaterial;
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen::sim::simulator::FRAME_RATE;
use deformgen_tests::{INTEGRATORS, cloth, max_strain, rope, run, simulator};
use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;

#[test]
fn pinned_rope_hangs_and_comes_to_rest() {
    for kind in INTEGRATORS {
        // A 20 cm rope, horizontal at 40 cm, pinned at its -x end: it swings down and settles.
        let mut body = rope(0.2, [0.3, 0.0, 0.4]);
        let min_x = body.rest().iter().map(|p| p.x).fold(f32::MAX, f32::min);
        let rest_in_order = body.positions_in_original_order(&body.rest_state());
        let pinned: Vec<u32> = (0..body.len() as u32)
            .filter(|&i| rest_in_order[i as usize].x < min_x + 0.004)
            .collect();
        body.pin(&pinned).unwrap();
        let mut state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let mut sim = simulator(kind, 2);
        let frames = match kind {
            deformgen::sim::integrator::IntegratorKind::Phystwin => 120,
            _ => 150,
        };
        run(&mut sim, &body, &mut state, &mut world, frames);
        // The pinned particles have not moved at all, and have no velocity.
        let at_rest = body.rest_state();
        let held: Vec<usize> = (0..body.len()).filter(|&i| body.is_pinned(i)).collect();
        assert_eq!(held.len(), pinned.len(), "{kind}: pinned particles");
        for &i in &held {
            assert_eq!(
                state.x[i], at_rest.x[i],
                "{kind}: pinned particle {i} moved"
            );
            assert_eq!(
                state.v[i],
                Vec3::ZERO,
                "{kind}: pinned particle {i} has a velocity"
            );
        }
        let energy = state.kinetic_energy(&body);
        let speed = (2.0 * energy / body.len() as f64).sqrt();
        let strain = max_strain(&body, &state);
        // The rope's reach: the farthest particle from the pinned end, against 0.2 m at rest.
        let anchor = Vec3::new(min_x, 0.0, 0.41);
        let reach = state
            .x
            .iter()
            .map(|p| p.distance(anchor))
            .fold(0.0f32, f32::max);
        let rest_reach = body
            .rest()
            .iter()
            .map(|p| p.distance(anchor))
            .fold(0.0f32, f32::max);
        let lowest = state.x.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        println!(
            "{kind}: after {frames} frames kinetic energy {energy:.4} J (rms speed {speed:.4} m/s), max strain {strain:.4}, lowest z {lowest:.3}, \
             reach {reach:.4} m (rest {rest_reach:.4} m)"
        );
        assert!(
            lowest < 0.4 - 0.05,
            "{kind}: the rope did not swing down (lowest z {lowest})"
        );
        // Each particle weighs 1 kg (PhysTwin's convention), so the root strains visibly; the rope's
        // reach stays within 10% of its rest length.
        assert!(
            (reach / rest_reach - 1.0).abs() < 0.10,
            "{kind}: reach {reach} m against {rest_reach} m at rest"
        );
        assert!(strain < 0.6, "{kind}: a spring is strained by {strain}");
        // PhysTwin's drag (3/s) halves speed every 0.23 s: it has settled to below 2 cm/s.
        let bound = 0.03;
        assert!(
            speed < bound,
            "{kind}: rms speed {speed} m/s after {frames} frames"
        );
        let pinned_moved = body
            .rest()
            .iter()
            .zip(&state.x)
            .filter(|(r, x)| r.distance(**x) > 0.0)
            .count();
        assert!(
            pinned_moved >= body.len() - pinned.len(),
            "free particles must move"
        );
    }
}

#[test]
fn dropped_cloth_rests_on_the_table() {
    for kind in INTEGRATORS {
        let body = cloth(0.12, [0.4, 0.0, 0.03], true);
        let mut state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let mut sim = simulator(kind, 2);
        run(&mut sim, &body, &mut state, &mut world, 30);
        let lowest = state.x.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        let highest = state.x.iter().map(|p| p.z).fold(f32::MIN, f32::max);
        println!("{kind}: cloth z in [{lowest:.5}, {highest:.5}] after 1 s");
        assert!(
            lowest > world.ground_height() - 0.001,
            "{kind}: a particle sank to z = {lowest}"
        );
        assert!(
            highest < 0.01,
            "{kind}: the cloth has not landed (highest z {highest})"
        );
    }
}

#[test]
fn rope_pushed_against_the_clip_does_not_pass_through() {
    for kind in INTEGRATORS {
        // A rope along x at y = 0, square across the clip's tunnel; a pusher drives it into the clip.
        let body = rope(0.16, [0.62, 0.0, 0.0]);
        let mut state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let clip = FixtureSpec::paper_clip();
        let (shape, pose) = (clip.collider_shape(), clip.pose());
        world
            .add_fixture(&clip.name, shape.clone(), pose, ContactMaterial::FIXTURE)
            .unwrap();
        let pusher_shape = SharedShape::cuboid(0.04, 0.005, 0.02);
        let pusher_pose = |y: f32| Pose::from_translation(Vec3::new(0.62, y, 0.015));
        let pusher = world
            .add_kinematic(
                "pusher",
                pusher_shape,
                pusher_pose(-0.02),
                ContactMaterial::FINGER,
            )
            .unwrap();
        let mut sim = simulator(kind, 2);
        for frame in 0..30 {
            // 0.1 m/s along +y until the pusher's face presses the rope onto the clip's posts, then hold.
            let y = (-0.02 + 0.1 * (frame + 1) as f32 / FRAME_RATE).min(0.008);
            world.set_kinematic_target(pusher, pusher_pose(y)).unwrap();
            sim.step(&body, &mut state, &mut world);
        }
        let inside = state
            .x
            .iter()
            .filter(|p| shape.contains_point(&pose, **p))
            .count();
        let back = pose.transform_point(Vec3::new(0.0, 0.0175, 0.0)).y;
        let beyond = state.x.iter().filter(|p| p.y > back).count();
        let nearest = state
            .x
            .iter()
            .map(|p| shape.distance_to_point(&pose, *p, true))
            .fold(f32::MAX, f32::min);
        println!(
            "{kind}: closest particle {nearest:.4} m from the clip, {inside} inside, {beyond} beyond it"
        );
        assert_eq!(inside, 0, "{kind}: {inside} particles inside the clip");
        assert_eq!(
            beyond, 0,
            "{kind}: {beyond} particles passed through the clip"
        );
        assert!(
            nearest < 0.003,
            "{kind}: the rope never reached the clip (closest {nearest} m)"
        );
    }
}
