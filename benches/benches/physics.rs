//! Criterion benchmarks of one simulated 30 Hz frame of the push scene, per
//! bundled object, integrator and thread count. `deformgen bench physics`
//! measures the same scene over longer runs; benches/README.md has the figures.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::object::ObjectSpec;
use deformgen::sim::push_scene::{PUSH_SPEED, PushScene};
use deformgen::sim::simd::SimdLevel;
use deformgen::sim::simulator::{Simulator, SimulatorConfig};
use deformgen::sim::spring_kernel::{SpringForces, spring_forces};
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

/// PhysTwin's spring and dashpot force pass alone, on one thread, at every
/// SIMD level this CPU has: the figure to set beside a plain scalar port's
/// 6-13 ns per spring.
fn phystwin_spring_forces(c: &mut Criterion) {
    let body = object("cloth").build().expect("bundled object builds");
    let state = body.rest_state();
    let mut forces = SpringForces::default();
    let mut group = c.benchmark_group("phystwin_spring_forces");
    group.throughput(Throughput::Elements(body.springs().len() as u64));
    // Outside a simulator's pool the kernel runs on rayon's global pool: make it one thread.
    // (Only this benchmark uses the global pool; a second build would fail harmlessly.)
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build_global();
    for level in SimdLevel::available() {
        group.bench_function(format!("cloth/{level}"), |b| {
            b.iter(|| spring_forces(level, &body, &state.x, &state.v, &mut forces))
        });
    }
    group.finish();
}

criterion_group!(benches, frame, phystwin_spring_forces);
criterion_main!(benches);
