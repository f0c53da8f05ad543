//! Same inputs, same state, bit for bit, whatever the number of threads.

use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::push_scene::PushScene;
use deformgen_tests::{INTEGRATORS, cloth, run_scene, simulator};

#[test]
fn one_and_two_threads_give_identical_states() {
    for kind in INTEGRATORS.into_iter().chain([IntegratorKind::Pd]) {
        let frames = match kind {
            IntegratorKind::Phystwin => 4,
            IntegratorKind::Pd => 10,
            _ => 20,
        };
        // A cloth large enough that every parallel loop splits across threads, with self-collision.
        let body = cloth(0.3, [0.4, 0.0, 0.02], true);
        assert!(
            body.len() > 2048,
            "the body must be large enough to run in parallel"
        );
        let mut states = Vec::new();
        for threads in [1, 2] {
            let mut scene = PushScene::new(body.clone(), 0.2).unwrap();
            let mut sim = simulator(kind, threads);
            run_scene(&mut scene, &mut sim, frames);
            states.push(scene.state);
        }
        let differing = states[0]
            .x
            .iter()
            .zip(&states[1].x)
            .filter(|(a, b)| a.to_array() != b.to_array())
            .count();
        assert_eq!(
            differing, 0,
            "{kind}: {differing} positions differ between 1 and 2 threads"
        );
        assert_eq!(
            states[0], states[1],
            "{kind}: velocities differ between 1 and 2 threads"
        );
        assert_ne!(states[0].x, body.rest(), "{kind}: nothing moved");
    }
}
