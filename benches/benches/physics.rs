//! Criterion benchmarks of one simulated 30 Hz frame of the push scene, per
//! bundled object, integrator and thread count. `deformgen bench physics`
//! measures the same scene over longer runs; benches/README.md has the figures.

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use deformgen::bench::physics::PUSH_SPEED;
use deformgen::bench::push_scene::PushScene;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::object::ObjectSpec;
use deformgen::sim::simulator::{Simulator, SimulatorConfig};
use std::path::Path;

fn object(name: &str) -> ObjectSpec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../assets/objects")
        .join(format!("{name}.toml"));
    ObjectSpec::from_file(&path).expect("bundled object")
}

fn frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("frame");
    group.sample_size(10);
    for name in ["rope", "toy", "cloth"] {
        let spec = object(name);
        for kind in [IntegratorKind::Xpbd, IntegratorKind::Phystwin] {
            for threads in [1, 2] {
                let body = spec.build().expect("bundled object builds");
                let mut scene = PushScene::new(body, PUSH_SPEED).expect("scene");
                let mut sim =
                    Simulator::new(SimulatorConfig::new(kind, threads)).expect("simulator");
                let id = BenchmarkId::new(format!("{name}/{kind}"), threads);
                group.bench_function(id, |b| b.iter(|| scene.advance(&mut sim)));
            }
        }
    }
    group.finish();
}

criterion_group!(benches, frame);
criterion_main!(benches);
