//! The gripper closes on a rope until both fingers press harder than the stop
//! force, holds, and lifts the rope by friction, under our rule and the
//! released one (inner faces, re-tightening, the released mesh contact).

use deformgen::robot::gripper::{Gripper, GripperRule, GripperSpec};
use deformgen::sim::integrator::FrameReport;
use deformgen::sim::material::ContactRule;
use deformgen::sim::rigid_world::{RigidWorld, TableSpec};
use deformgen_tests::{INTEGRATORS, centroid, rope, simulator};
use glam::{Quat, Vec3};
use rapier3d::math::Pose;

/// The tool pointing down at `(x, y, z)`: its y axis (the jaw) across a rope along x.
fn tool(x: f32, y: f32, z: f32) -> Pose {
    Pose::from_parts(
        Vec3::new(x, y, z),
        Quat::from_rotation_x(std::f32::consts::PI),
    )
}

#[test]
fn fingers_stop_on_contact_force_and_lift_the_rope() {
    let rules = [
        (GripperRule::Ours, ContactRule::Ours, 2.0e4),
        (GripperRule::Released, ContactRule::Released, 3.0e4),
    ];
    for kind in INTEGRATORS {
        for (rule, contact, stop_force) in rules {
            let body = rope(0.2, [0.4, 0.0, 0.0]);
            let mut state = body.rest_state();
            let mut world = RigidWorld::new(&TableSpec::default());
            let spec = GripperSpec {
                rule,
                stop_force,
                ..GripperSpec::default()
            };
            let mut gripper =
                Gripper::new(&mut world, spec.clone(), contact, tool(0.4, 0.0, 0.002)).unwrap();
            let grasped: Vec<usize> = (0..body.len())
                .filter(|&i| (body.rest()[i].x - 0.4).abs() < 0.008)
                .collect();
            let start = centroid(&state, &grasped);
            let mut sim = simulator(kind, 2);
            let mut report = FrameReport::default();
            let mut gaps = Vec::new();
            // 20 frames closing, 30 lifting 10 cm, 10 holding.
            for frame in 0..60 {
                let t = (frame + 1) as f32;
                let closure = (t / 20.0).min(1.0);
                let lift = 0.1 * ((t - 20.0) / 30.0).clamp(0.0, 1.0);
                gripper
                    .command(&mut world, tool(0.4, 0.0, 0.002 + lift), closure, &report)
                    .unwrap();
                report = sim.step(&body, &mut state, &mut world);
                gaps.push(gripper.gap());
            }
            let rise = centroid(&state, &grasped).z - start.z;
            let held = gaps[19];
            let forces: Vec<f32> = gripper
                .fingers()
                .iter()
                .map(|f| report.contact_force[f.0])
                .collect();
            println!(
                "{kind}, {rule:?} rule: gap held at {held:.4} m, finger forces {forces:?} N, grasped part rose {rise:.4} m"
            );
            // Touching: a 2 cm rope and a 5 mm contact margin a side leave 3 cm between the faces.
            assert!(
                held > 0.005 && held < 0.03,
                "{kind}: the fingers did not stop on the 2 cm rope (gap {held})"
            );
            // Ours holds its gap; the released rule only ever closes further while it holds.
            match rule {
                GripperRule::Ours => assert!(
                    gaps[19..].iter().all(|g| *g == held),
                    "{kind}: the gap changed while stalled"
                ),
                GripperRule::Released => assert!(
                    gaps[19..].windows(2).all(|w| w[1] <= w[0]) && gripper.is_holding(),
                    "{kind}: the released hold opened or let go: {gaps:?}"
                ),
            }
            assert!(
                rise > 0.085,
                "{kind}, {rule:?}: the grasped part rose only {rise} m"
            );
        }
    }
}
