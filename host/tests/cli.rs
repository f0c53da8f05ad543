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

#[test]
fn bench_physics_prints_json_with_every_field() {
    let text = success(&[
        "bench",
        "physics",
        "--task",
        "rope",
        "--integrator",
        "xpbd",
        "--threads",
        "1",
        "--frames",
        "2",
        "--warmup",
        "0",
        "--json",
    ]);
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
    assert!(json["frames_per_s"].as_f64().unwrap() > 0.0);
}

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
}
