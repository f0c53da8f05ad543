//! The `deformgen` command line, run as a user runs it: `tasks` and
//! `bench physics`, their output, and how bad arguments fail.

use std::process::Command;

/// Runs deformgen with `args`, checks that it succeeds, and returns what it printed.
fn success(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen");
    assert!(
        out.status.success(),
        "deformgen {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("utf-8 output")
}

/// Runs deformgen with `args`, checks that it fails, and returns what it printed on stderr.
fn failure(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen");
    assert!(!out.status.success(), "deformgen {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn tasks_lists_the_three_bundled_tasks() {
    let text = success(&["tasks"]);
    for (task, criterion) in [
        ("rope", "rope_routing"),
        ("toy", "toy_packing"),
        ("cloth", "cloth_folding"),
    ] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(task) && l.contains(criterion)),
            "{task} missing from:\n{text}"
        );
    }
    assert!(
        failure(&["--assets", "/nonexistent", "tasks"])
            .contains("cannot list tasks in /nonexistent/tasks")
    );
}

/// `bench physics --json` of the rope with xpbd on `threads` threads, 2 timed frames, with `extra`.
#[cfg(feature = "bench")]
fn bench_rope_xpbd(threads: &str, extra: &[&str]) -> String {
    let mut args = vec![
        "bench",
        "physics",
        "--task",
        "rope",
        "--integrator",
        "xpbd",
        "--threads",
        threads,
        "--frames",
        "2",
        "--warmup",
        "0",
        "--json",
    ];
    args.extend_from_slice(extra);
    success(&args)
}

#[cfg(feature = "bench")]
#[test]
fn bench_physics_prints_json_with_every_field() {
    let text = bench_rope_xpbd("1", &[]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1, "one run, one line: {text}");
    let json: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    for field in [
        "task",
        "integrator",
        "threads",
        "particles",
        "springs",
        "frames_per_s",
        "ns_per_spring_substep",
    ] {
        assert!(json.get(field).is_some(), "missing {field} in {json}");
    }
    assert_eq!(json["task"], "rope");
    assert_eq!(json["integrator"], "xpbd");
    assert_eq!(json["threads"], 1);
    assert!(json["particles"].as_u64().unwrap() > 1500);
    // The two rates are one measurement: frames/s x substeps x springs x ns = 1e9.
    let per_second = json["frames_per_s"].as_f64().unwrap();
    let ns = json["ns_per_spring_substep"].as_f64().unwrap();
    let work = json["substeps"].as_f64().unwrap() * json["springs"].as_f64().unwrap();
    let product = per_second * work * ns;
    assert!((product / 1e9 - 1.0).abs() < 1e-6, "{json}");
}

#[cfg(feature = "bench")]
#[test]
fn bench_physics_runs_every_simd_level_side_by_side() {
    use deformgen::sim::simd::SimdLevel;
    let text = bench_rope_xpbd("1", &["--simd", "all"]);
    let levels: Vec<String> = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["simd"].to_string())
        .collect();
    let available: Vec<String> = SimdLevel::available()
        .iter()
        .map(|l| format!("\"{l}\""))
        .collect();
    assert_eq!(levels, available, "{text}");
}

/// Runs deformgen with `DEFORMGEN_SIMD` set to `level`.
fn with_simd(level: &str, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .env("DEFORMGEN_SIMD", level)
        .args(args)
        .output()
        .expect("run deformgen")
}

#[test]
fn an_unknown_or_missing_simd_level_is_refused_and_nothing_is_written() {
    use deformgen::sim::simd::SimdLevel;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let foreign = if cfg!(target_arch = "aarch64") {
        "avx2"
    } else {
        "neon"
    };
    for (level, says) in [("avx1024", "names no SIMD level"), (foreign, "has no")] {
        let run = with_simd(
            level,
            &[
                "generate",
                "--task",
                "rope",
                "--states",
                "1",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success(), "{level}: {stderr}");
        assert!(stderr.contains(says) && stderr.contains(level), "{stderr}");
        for available in SimdLevel::available() {
            assert!(stderr.contains(available.name()), "{stderr}");
        }
        assert!(!out.exists(), "{level}: the run wrote {}", out.display());
    }
    let widest = SimdLevel::widest();
    let run = with_simd(widest.name(), &["tasks"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
}

#[cfg(feature = "bench")]
#[test]
fn bench_physics_with_fidelity_adds_the_worst_measure() {
    // The drop alone: the shortest scene (30 frames against phystwin).
    let text = bench_rope_xpbd("2", &["--fidelity", "--fidelity-scene", "drop"]);
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(
        lines.len(),
        2,
        "the speed row, then the fidelity row: {text}"
    );
    let row: serde_json::Value = serde_json::from_str(lines[1]).unwrap();
    assert_eq!(row["task"], "rope");
    assert_eq!(row["integrator"], "xpbd");
    assert_eq!(row["worst_scene"], "drop", "{row}");
    let gap = row["gap"].as_f64().unwrap();
    let limit = row["bound"]["limit"].as_f64().unwrap();
    // The worst measure decides: every measure is within its bound exactly when it is.
    assert_eq!(row["all_within"], gap <= limit, "{row}");
}

#[cfg(feature = "bench")]
#[test]
fn bad_bench_arguments_and_missing_assets_are_reported() {
    assert!(failure(&["bench", "physics", "--integrator", "euler"]).contains("euler"));
    let err = failure(&[
        "--assets",
        "/nonexistent",
        "bench",
        "physics",
        "--task",
        "rope",
        "--frames",
        "1",
    ]);
    assert!(
        err.contains("cannot read object file /nonexistent/objects/rope.toml"),
        "{err}"
    );
    let err = failure(&[
        "bench",
        "physics",
        "--threads",
        "0",
        "--task",
        "rope",
        "--frames",
        "1",
    ]);
    assert!(err.contains("threads must be at least 1"), "{err}");
    // Scenes the benchmark cannot run are refused before any row is printed.
    let refused = |extra: &[&str], says: &str| {
        let mut args = vec!["bench", "physics", "--integrator", "xpbd", "--frames", "1"];
        args.extend_from_slice(extra);
        let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
            .args(&args)
            .output()
            .expect("run deformgen");
        assert!(!out.status.success(), "{args:?} was accepted");
        let (stdout, stderr) = (
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr),
        );
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(stdout.is_empty(), "{args:?} printed {stdout}");
    };
    refused(
        &["--task", "rope", "--fidelity", "--fidelity-scene", "demo"],
        "--fidelity-scene demo: the benchmark holds the object alone (hang, lift, drop, push)",
    );
    refused(
        &["--task", "toy", "--fidelity", "--fidelity-scene", "lift"],
        "toy allows none of the scenes asked (lift); it allows hang, drop, push",
    );
    refused(
        &["--task", "rope", "--fidelity-scene", "drop"],
        "--fidelity",
    );
}

/// A short rope script that never grasps: 20 frames from the start pose towards the rope.
const IDLE_ROPE_SCRIPT: &str = r#"
task = "rope"
description = "Moves towards the rope and does nothing."

[[keyframes]]
frame = 0
position = [0.2568, 0.0, 0.2285]
gripper = 0.0

[[keyframes]]
frame = 19
position = [0.4, 0.05, 0.2]
yaw_deg = 90.0
gripper = 0.5
"#;

/// Reads a float32 `.npy` file: its shape and values.
fn npy(path: &std::path::Path) -> (Vec<u64>, Vec<f32>) {
    let bytes = std::fs::read(path).unwrap();
    let file = npyz::NpyFile::new(&bytes[..]).unwrap();
    let shape = file.shape().to_vec();
    (shape, file.into_vec::<f32>().unwrap())
}

#[test]
fn demo_refuses_a_failing_script_and_replay_writes_every_frame() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("idle.keyframes.toml");
    std::fs::write(&script, IDLE_ROPE_SCRIPT).unwrap();
    let demo = dir.path().join("idle.json");
    let (script_arg, demo_arg) = (script.to_str().unwrap(), demo.to_str().unwrap());
    let err = failure(&["demo", "--keyframes", script_arg, "--out", demo_arg]);
    assert!(err.contains("does not succeed on task rope"), "{err}");
    assert!(!demo.exists(), "a failing script wrote its demo");
    let text = success(&[
        "demo",
        "--keyframes",
        script_arg,
        "--out",
        demo_arg,
        "--allow-failure",
    ]);
    assert!(text.contains("success: false"), "{text}");

    let out = dir.path().join("replay");
    let out_arg = out.to_str().unwrap();
    let args = [
        "replay", "--task", "rope", "--demo", demo_arg, "--out", out_arg,
    ];
    let text = success(&args);
    assert!(text.contains("routed frames: 0 of the last 20"), "{text}");
    assert!(text.contains("success: false"), "{text}");
    let (shape, particles) = npy(&out.join("particles.npy"));
    assert_eq!(shape[0], 20);
    assert_eq!(shape[2], 3);
    assert!(shape[1] > 1500 && particles.iter().all(|v| v.is_finite()));
    let (shape, states) = npy(&out.join("states.npy"));
    assert_eq!(shape, [20, 8]);
    let (shape, commands) = npy(&out.join("commands.npy"));
    assert_eq!(shape, [20, 8]);
    // The executed tool lags the commanded one (the command filter).
    let last = 19 * 8;
    let lag: f32 = (0..3)
        .map(|k| (states[last + k] - commands[last + k]).powi(2))
        .sum::<f32>()
        .sqrt();
    assert!(lag > 0.01, "executed within {lag} m of the command");
    assert_eq!(&commands[last..last + 3], &[0.4, 0.05, 0.2]);
    let outcome: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("outcome.json")).unwrap()).unwrap();
    assert_eq!(outcome["kind"], "rope_routing");
    assert_eq!(outcome["success"], false);

    // A second replay into the same folder is refused unless forced.
    let err = failure(&args);
    assert!(err.contains("particles.npy already exists"), "{err}");
    let forced: Vec<&str> = args.iter().copied().chain(["--force"]).collect();
    success(&forced);
}

#[test]
fn bad_replay_arguments_are_reported() {
    let err = failure(&["replay", "--task", "ropes"]);
    assert!(
        err.contains("cannot read task file") && err.contains("ropes.toml"),
        "{err}"
    );
    let err = failure(&["replay", "--task", "rope", "--demo", "/nonexistent.json"]);
    assert!(
        err.contains("cannot read demonstration /nonexistent.json"),
        "{err}"
    );
    let toy_demo = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/demos/toy.json");
    let err = failure(&["replay", "--task", "rope", "--demo", toy_demo]);
    assert!(err.contains("is for task `toy`, not `rope`"), "{err}");
    let err = failure(&[
        "demo",
        "--keyframes",
        "/nonexistent.toml",
        "--out",
        "x.json",
    ]);
    assert!(
        err.contains("cannot read keyframe file /nonexistent.toml"),
        "{err}"
    );
}

#[test]
fn render_writes_both_cameras_and_their_depth_and_refuses_a_frame_past_the_end() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().to_str().unwrap();
    success(&[
        "render", "--task", "rope", "--size", "106x60", "--depth", "--out", out,
    ]);
    for camera in ["front", "wrist"] {
        let rgb = image::open(dir.path().join(format!("{camera}.png"))).unwrap();
        assert_eq!((rgb.width(), rgb.height()), (106, 60));
        let depth = image::open(dir.path().join(format!("{camera}_depth.png"))).unwrap();
        let depth = depth.as_luma16().expect("16-bit depth");
        // The table is in front of both cameras: some depths of 0.2 m to 1.5 m.
        assert!(
            depth.pixels().any(|p| (200..1500).contains(&p.0[0])),
            "{camera}: no depth in range"
        );
    }
    let message = failure(&[
        "render", "--task", "rope", "--frame", "100000", "--out", out,
    ]);
    assert!(message.contains("past the trajectory"), "{message}");
}
