//! `deformgen bench physics --json` prints one JSON object per run with the
//! documented fields, and bad arguments fail with a message.

use std::process::Command;

fn deformgen() -> Command {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
}

#[test]
fn bench_physics_prints_json_with_every_field() {
    let out = deformgen()
        .args([
            "bench",
            "physics",
            "--task",
            "rope",
            "--integrator",
            "xpbd",
            "--threads",
            "1",
        ])
        .args(["--frames", "2", "--warmup", "0", "--json"])
        .output()
        .expect("run deformgen");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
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

/// Runs deformgen with `args`, checks that it fails, and returns what it printed on stderr.
fn failure(args: &[&str]) -> String {
    let out = deformgen().args(args).output().expect("run deformgen");
    assert!(!out.status.success(), "deformgen {args:?} succeeded");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn bad_arguments_and_missing_assets_are_reported() {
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
