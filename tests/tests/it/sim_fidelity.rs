//! Fidelity of the fast integrator against the PhysTwin reference: the same
//! 60-frame push on a rope and on a cloth ends within a stated Chamfer
//! distance, relative to the object's size. The figures go to benches/README.md.

use deformgen::analysis::chamfer::{chamfer_distance, extent};
use deformgen::sim::body::Body;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::push_scene::PushScene;
use deformgen_tests::{cloth, rope, run_scene, simulator};

/// Largest Chamfer distance between the two integrators' final states, as a fraction of the object's extent.
const MAX_RELATIVE_CHAMFER: f32 = 0.03;

fn compare(name: &str, body: Body) {
    let mut finals = Vec::new();
    for kind in [IntegratorKind::Phystwin, IntegratorKind::Xpbd] {
        let mut scene = PushScene::new(body.clone(), 0.1).unwrap();
        let mut sim = simulator(kind, 2);
        run_scene(&mut scene, &mut sim, 60);
        finals.push((kind, scene.state.x.clone()));
    }
    let size = extent(body.rest());
    let moved = chamfer_distance(body.rest(), &finals[0].1);
    let gap = chamfer_distance(&finals[0].1, &finals[1].1);
    println!(
        "fidelity {name}: {} particles, extent {size:.3} m; the push moved it by Chamfer {moved:.4} m; \
         xpbd vs phystwin Chamfer {gap:.5} m = {:.2}% of extent",
        body.len(),
        100.0 * gap / size
    );
    assert!(
        moved > 0.005,
        "{name}: the push barely moved the object ({moved} m)"
    );
    assert!(
        gap < MAX_RELATIVE_CHAMFER * size,
        "{name}: xpbd ends {gap} m from phystwin, over {MAX_RELATIVE_CHAMFER} of {size} m"
    );
}

#[test]
fn rope_push_matches_phystwin() {
    compare("rope", rope(0.3, [0.4, 0.0, 0.0]));
}

#[test]
fn cloth_push_matches_phystwin() {
    compare("cloth", cloth(0.15, [0.4, 0.0, 0.0], true));
}
