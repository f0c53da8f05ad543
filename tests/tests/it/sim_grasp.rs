//! Grasping by contact and friction: two kinematic fingers close on a rope
//! and lift it 10 cm; the grasped part rises with them and no particle passes
//! through a finger.

use deformgen::sim::material::ContactMaterial;
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen_tests::{INTEGRATORS, centroid, rope, simulator};
use glam::Vec3;
use rapier3d::geometry::SharedShape;
use rapier3d::math::Pose;

/// Finger half extents: 2 cm along the rope, 5 mm thick, 2 cm tall.
const FINGER: Vec3 = Vec3::new(0.01, 0.0025, 0.01);

#[test]
fn two_fingers_lift_a_rope_by_friction() {
    for kind in INTEGRATORS {
        let body = rope(0.2, [0.4, 0.0, 0.0]);
        let mut state = body.rest_state();
        let mut world = RigidWorld::new(&TableSpec::default());
        let shape = SharedShape::cuboid(FINGER.x, FINGER.y, FINGER.z);
        let centre_z = 0.012;
        let finger_pose = |side: f32, gap: f32, lift: f32| {
            Pose::from_translation(Vec3::new(0.4, side * (gap + FINGER.y), centre_z + lift))
        };
        let open = 0.025;
        // Closed: the inner faces 1.1 cm from the rope axis; with the 5 mm contact margin they squeeze it by 4 mm a side.
        let closed = 0.011;
        let fingers = [1.0f32, -1.0].map(|side| {
            world
                .add_kinematic(
                    "finger",
                    shape.clone(),
                    finger_pose(side, open, 0.0),
                    ContactMaterial::FINGER,
                )
                .unwrap()
        });
        let grasped: Vec<usize> = (0..body.len())
            .filter(|&i| (body.rest()[i].x - 0.4).abs() < 0.008)
            .collect();
        let start = centroid(&state, &grasped);
        let mut sim = simulator(kind, 2);
        let mut through = 0;
        // 15 frames closing, 30 lifting 10 cm, 15 holding.
        for frame in 0..60 {
            let t = (frame + 1) as f32;
            let gap = open + (closed - open) * (t / 15.0).min(1.0);
            let lift = 0.1 * ((t - 15.0) / 30.0).clamp(0.0, 1.0);
            for (finger, side) in fingers.iter().zip([1.0f32, -1.0]) {
                world
                    .set_kinematic_target(*finger, finger_pose(side, gap, lift))
                    .unwrap();
            }
            sim.step(&body, &mut state, &mut world);
            assert!(state.is_finite(), "{kind}: diverged at frame {frame}");
            // Through a finger: on the far side of its inner face, within its extent.
            through += state
                .x
                .iter()
                .filter(|p| {
                    (p.x - 0.4).abs() < FINGER.x
                        && (p.z - centre_z - lift).abs() < FINGER.z
                        && p.y.abs() > gap + 0.001
                })
                .count();
        }
        let rise = centroid(&state, &grasped).z - start.z;
        let far: Vec<usize> = (0..body.len())
            .filter(|&i| (body.rest()[i].x - 0.4).abs() > 0.08)
            .collect();
        let far_rise = centroid(&state, &far).z - start.z;
        println!(
            "{kind}: grasped part rose {rise:.4} m (rope ends {far_rise:.4} m); {through} particle-frames through a finger"
        );
        assert!(
            rise > 0.085,
            "{kind}: the grasped part rose only {rise} m of the fingers' 0.1 m"
        );
        assert_eq!(through, 0, "{kind}: particles passed through a finger");
    }
}
