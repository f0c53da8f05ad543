//! Same inputs, same state, bit for bit, whatever the number of threads and
//! whatever the SIMD level the kernels run at.

use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::push_scene::PushScene;
use deformgen::sim::simd::SimdLevel;
use deformgen_tests::{INTEGRATORS, cloth, run_scene, simulator_at};

#[test]
fn every_level_and_thread_count_gives_identical_states() {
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
        let mut runs = Vec::new();
        for simd in SimdLevel::available() {
            for threads in [1, 2] {
                let mut scene = PushScene::new(body.clone(), 0.2).unwrap();
                let mut sim = simulator_at(kind, threads, simd);
                run_scene(&mut scene, &mut sim, frames);
                runs.push((simd, threads, scene.state));
            }
        }
        let (first_simd, _, first) = &runs[0];
        assert_ne!(first.x, body.rest(), "{kind}: nothing moved");
        for (simd, threads, state) in &runs[1..] {
            let differing = first
                .x
                .iter()
                .zip(&state.x)
                .filter(|(a, b)| a.to_array() != b.to_array())
                .count();
            assert_eq!(
                differing, 0,
                "{kind}: {differing} positions differ between {first_simd} on 1 thread and {simd} on {threads}"
            );
            assert_eq!(
                first, state,
                "{kind}: velocities differ between {first_simd} on 1 thread and {simd} on {threads}"
            );
        }
    }
}
