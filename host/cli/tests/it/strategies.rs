//! The four perturbation strategies, as built plugins, on the three bundled
//! tasks: their states are finite, of the object's size and the same for a
//! seed whatever the worker count; `dynamics` deforms the object far more
//! than `rigid-grid` and stays within the plausibility bounds, while large
//! per-particle noise does not.

use crate::common::{STRATEGIES, WORKSPACE, strategy_plugins};
use deformgen::analysis::plausibility::Bounds;
use deformgen::analysis::procrustes::split;
use deformgen::episode::demo::Demo;
use deformgen::pipeline::perturb::{Made, Source};
use deformgen::pipeline::perturb_run::{RunConfig, RunError, Shard, run};
use deformgen::pipeline::progress::{Progress, ignore};
use deformgen::plugin::Plugin;
use deformgen::plugin::hot_swap::HotPlugin;
use deformgen::plugin::resolve;
use deformgen::sim::integrator::IntegratorKind;
use deformgen::sim::simulator::{Simulator, SimulatorConfig};
use deformgen::task::spec::Task;
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::path::Path;

/// Task `name` with its source prepared, under xpbd whatever the task's
/// default (the strategies are under test, not the integrator, and the
/// toy's default, the reference, is twenty times slower); `short` cuts the
/// random walk and settling.
fn source(name: &str, short: bool) -> Source {
    let assets = Path::new(WORKSPACE).join("assets");
    let mut task = Task::from_file(&assets.join(format!("tasks/{name}.toml"))).unwrap();
    task.spec.integrator = IntegratorKind::Xpbd;
    if short {
        let a = &mut task.spec.augmentation;
        (a.steps, a.settle_before, a.settle_after, a.hold_frames) = (30, 5, 10, 5);
    }
    let demo_path = assets.join(format!("demos/{name}.json"));
    let demo = Demo::from_file(&demo_path).unwrap();
    let initial = demo
        .initial_state_for(&demo_path, name, &task.body)
        .unwrap();
    let mut simulator = simulator(&task);
    Source::prepare(&task, &demo, initial, &mut simulator).unwrap()
}

fn simulator(task: &Task) -> Simulator {
    Simulator::new(SimulatorConfig::new(task.spec.integrator, 1)).unwrap()
}

fn plugin(strategy: &str) -> Plugin {
    let scratch = std::env::temp_dir();
    Plugin::load(
        &resolve(strategy, strategy_plugins()),
        PluginKind::Perturb,
        &scratch,
    )
    .unwrap()
}

fn make(source: &Source, plugin: &Plugin, index: u64, params: &str) -> Made {
    let seed = 1000 + index;
    source
        .make(plugin, params, index, seed, &mut simulator(&source.task))
        .unwrap()
}

#[test]
fn every_strategy_on_every_task_makes_finite_states_of_the_object_deterministically() {
    for task in ["rope", "toy", "cloth"] {
        let source = source(task, true);
        for strategy in STRATEGIES {
            let plugin = plugin(strategy);
            let params = source.task.spec.strategy_params(plugin.name());
            let first = make(&source, &plugin, 3, &params);
            let again = make(&source, &plugin, 3, &params);
            assert_eq!(
                first.positions.len(),
                source.task.body.len(),
                "{task} {strategy}"
            );
            assert!(
                first.positions.iter().flatten().all(|v| v.is_finite()),
                "{task} {strategy}"
            );
            assert_eq!(
                first.positions, again.positions,
                "{task} {strategy}: not deterministic"
            );
            let other = make(&source, &plugin, 4, &params);
            assert_ne!(
                first.positions, other.positions,
                "{task} {strategy}: index ignored"
            );
            println!(
                "{task} {strategy}: {} {:?}",
                first.answer, first.plausibility
            );
        }
    }
}

/// The particle-noise plugin, and a run of 4 of its states into `out` on `workers`.
fn particle_noise(source: &Source, out: &Path, workers: usize) -> (HotPlugin, RunConfig) {
    let hot = HotPlugin::load(
        &resolve("particle-noise", strategy_plugins()),
        PluginKind::Perturb,
    )
    .unwrap();
    let config = RunConfig {
        strategy: "particle-noise".into(),
        count: 4,
        out: out.to_path_buf(),
        seed_base: Some(7),
        shard: Shard::ALL,
        workers,
        simulator: SimulatorConfig::new(source.task.spec.integrator, 1),
        reuse: None,
    };
    (hot, config)
}

#[test]
fn a_run_writes_the_same_states_with_one_worker_or_two() {
    let source = source("rope", true);
    let dirs = [tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap()];
    for (workers, dir) in [1, 2].into_iter().zip(&dirs) {
        let (hot, config) = particle_noise(&source, dir.path(), workers);
        let summary = run(&source, &hot, &config, &ignore).unwrap();
        assert_eq!(summary.written, 4);
    }
    for i in 0..4 {
        let file = format!("state_{i:06}.npy");
        let [a, b] = [0, 1].map(|k| std::fs::read(dirs[k].path().join(&file)).unwrap());
        assert_eq!(a, b, "{file} differs between 1 and 2 workers");
    }
}

#[test]
fn a_simulator_that_cannot_be_made_stops_the_run_before_any_state() {
    let source = source("rope", true);
    let dir = tempfile::tempdir().unwrap();
    let (hot, mut config) = particle_noise(&source, dir.path(), 2);
    config.simulator.substeps = Some(0);
    let events = std::sync::Mutex::new(Vec::new());
    let error = run(&source, &hot, &config, &|e| events.lock().unwrap().push(e)).unwrap_err();
    assert!(matches!(error, RunError::Simulator(_)), "{error}");
    assert!(
        error.to_string().contains("substeps must be at least 1"),
        "{error}"
    );
    // Nothing was computed: no state written, none reported done.
    let states = std::fs::read_dir(dir.path())
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("state_")
        })
        .count();
    assert_eq!(states, 0);
    let events = events.into_inner().unwrap();
    assert!(
        !events
            .iter()
            .any(|e| matches!(e, Progress::Advanced { .. })),
        "{events:?}"
    );
}

#[test]
fn dynamics_deforms_far_more_than_the_rigid_grid_and_stays_plausible_unlike_heavy_noise() {
    let source = source("rope", false);
    let body = &source.task.body;
    let initial = &source.initial;
    let bounds = Bounds::default();
    let residual = |strategy: &str, params: &str| -> (f64, Vec<Made>) {
        let plugin = plugin(strategy);
        // The median of three: a grid point that lays the rope on the clip
        // deforms it as it settles (rigid-grid state 1, 4.9 mm).
        let made: Vec<Made> = (0..3).map(|i| make(&source, &plugin, i, params)).collect();
        let mut residuals: Vec<f64> = made
            .iter()
            .map(|m| split(initial, &m.positions).residual_rms)
            .collect();
        residuals.sort_by(f64::total_cmp);
        (residuals[1], made)
    };
    let (dynamics, dynamic_states) =
        residual("dynamics", &source.task.spec.strategy_params("dynamics"));
    let (rigid, rigid_states) = residual(
        "rigid-grid",
        &source.task.spec.strategy_params("rigid-grid"),
    );
    println!(
        "residual RMS: dynamics {dynamics:.4} m, rigid-grid {rigid:.5} m, ratio {:.0}",
        dynamics / rigid
    );
    assert!(
        dynamics > 10.0 * rigid,
        "dynamics {dynamics} vs rigid-grid {rigid}"
    );
    for made in &rigid_states {
        println!("rigid-grid: {:?}", made.plausibility);
        assert!(
            made.plausibility.within(&bounds, body.len()),
            "{:?}",
            made.plausibility
        );
    }
    // Dynamics states may break the strain bound now and then (19 of 20 on
    // the rope pass in docs/reproducing-the-paper.md's table; here state 2 stretches one spring
    // 2.6 times), which is what the bounds are there to catch.
    let plausible = dynamic_states
        .iter()
        .inspect(|m| println!("dynamics: {:?}", m.plausibility))
        .filter(|m| m.plausibility.within(&bounds, body.len()))
        .count();
    assert!(plausible >= 2, "{plausible} of 3 dynamics states plausible");
    let noisy = r#"{"strategy": {"sigma": 0.02}}"#;
    let (_, noise_states) = residual("particle-noise", noisy);
    for made in &noise_states {
        println!("noise 2 cm: {:?}", made.plausibility);
        assert!(!made.plausibility.within(&bounds, body.len()));
    }
}

#[test]
fn analyze_compares_runs_in_a_table_json_and_two_plots() {
    let source = source("rope", true);
    let root = tempfile::tempdir().unwrap();
    let mut args = vec!["analyze".to_string()];
    for strategy in ["rigid-grid", "particle-noise"] {
        let hot =
            HotPlugin::load(&resolve(strategy, strategy_plugins()), PluginKind::Perturb).unwrap();
        let out = root.path().join(strategy);
        let config = RunConfig {
            strategy: strategy.into(),
            count: 3,
            out: out.clone(),
            seed_base: None,
            shard: Shard::ALL,
            workers: 2,
            simulator: SimulatorConfig::new(source.task.spec.integrator, 1),
            reuse: None,
        };
        run(&source, &hot, &config, &ignore).unwrap();
        args.extend(["--states".into(), out.display().to_string()]);
    }
    let report = root.path().join("report");
    args.extend(["--out".into(), report.display().to_string()]);
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(&args)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let table = std::fs::read_to_string(report.join("coverage.md")).unwrap();
    assert!(
        table.contains("| rigid-grid | 3 |") && table.contains("| particle-noise | 3 |"),
        "{table}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(report.join("coverage.json")).unwrap())
            .unwrap();
    assert_eq!(json["states"].as_array().unwrap().len(), 6);
    let rigid = &json["strategies"][0];
    assert!(
        rigid["median_residual_rms"].as_f64().unwrap() < 1e-3,
        "{rigid}"
    );
    assert!(
        rigid["median_translation"].as_f64().unwrap() > 0.05,
        "{rigid}"
    );
    for png in ["pca.png", "rigid_vs_residual.png"] {
        let bytes = std::fs::read(report.join(png)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{png}");
    }
    let missing = std::process::Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(["analyze", "--states", "/nonexistent", "--out"])
        .arg(&report)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&missing.stderr);
    assert!(
        err.contains("cannot read /nonexistent/index.jsonl"),
        "{err}"
    );
}

#[test]
fn states_made_from_the_same_inputs_are_copied_and_other_inputs_refused() {
    let source = source("rope", true);
    let [first, copying, fresh, reseeded] = [0; 4].map(|_| tempfile::tempdir().unwrap());
    let (hot, mut config) = particle_noise(&source, first.path(), 2);
    config.count = 3;
    assert_eq!(run(&source, &hot, &config, &ignore).unwrap().written, 3);

    // The first three copied, the fourth made; the same files as a run
    // that made all four.
    let (_, mut config) = particle_noise(&source, copying.path(), 2);
    config.reuse = Some(first.path().to_path_buf());
    let summary = run(&source, &hot, &config, &ignore).unwrap();
    assert_eq!((summary.reused, summary.written), (3, 1));
    let (_, config) = particle_noise(&source, fresh.path(), 2);
    run(&source, &hot, &config, &ignore).unwrap();
    for i in 0..4 {
        let file = format!("state_{i:06}.npy");
        let [a, b] = [&copying, &fresh].map(|d| std::fs::read(d.path().join(&file)).unwrap());
        assert_eq!(a, b, "{file}: the copy differs from the state made");
    }
    let lines = std::fs::read_to_string(copying.path().join("index.jsonl")).unwrap();
    assert_eq!(lines.lines().count(), 4, "{lines}");

    // Other seeds: nothing to copy.
    let (_, mut config) = particle_noise(&source, reseeded.path(), 2);
    config.seed_base = Some(8);
    config.reuse = Some(first.path().to_path_buf());
    let summary = run(&source, &hot, &config, &ignore).unwrap();
    assert_eq!((summary.reused, summary.written), (0, 4));

    // A folder with no states is refused, and nothing is written.
    let sub = first.path().join("sub");
    let (_, mut config) = particle_noise(&source, &sub, 2);
    config.reuse = Some(first.path().join("not-made"));
    let error = run(&source, &hot, &config, &ignore).unwrap_err();
    assert!(matches!(error, RunError::Reuse { .. }), "{error}");
    assert!(error.to_string().contains("index.jsonl"), "{error}");
    assert!(!sub.exists(), "the refused run wrote {}", sub.display());

    // Another task file: its states are neither copied nor resumed.
    let mut other = source.clone();
    other.task.spec.augmentation.steps += 1;
    let elsewhere = tempfile::tempdir().unwrap();
    let (_, mut config) = particle_noise(&other, elsewhere.path(), 2);
    config.reuse = Some(first.path().to_path_buf());
    let error = run(&other, &hot, &config, &ignore).unwrap_err();
    assert!(matches!(error, RunError::Reuse { .. }), "{error}");
    assert_eq!(std::fs::read_dir(elsewhere.path()).unwrap().count(), 0);
    let message = error.to_string();
    assert!(
        message.contains(&first.path().display().to_string()) && message.contains("other inputs"),
        "{message}"
    );
    let (_, config) = particle_noise(&other, first.path(), 2);
    let error = run(&other, &hot, &config, &ignore).unwrap_err();
    assert!(matches!(error, RunError::OtherInputs { .. }), "{error}");
    assert!(error.to_string().contains("another folder"), "{error}");
}
