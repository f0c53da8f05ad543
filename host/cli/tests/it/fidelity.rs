//! `deformgen fidelity` as a user runs it: an integrator held to itself
//! agrees exactly on every scene; `pd` against `phystwin` on a hanging and
//! a lifted rope is within issue 14's bounds, and the report's gaps and
//! verdicts follow from its values; scenes an object does not allow are refused.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn deformgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen")
}

/// The JSON report of `fidelity` on the 20 cm rope with `args`, on 2 threads.
fn short_rope_report(args: &[&str]) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let task = short_rope_task(dir.path());
    let mut all = vec!["fidelity", "--task", task.to_str().unwrap()];
    all.extend_from_slice(args);
    all.extend_from_slice(&["--threads", "2", "--json"]);
    let out = deformgen(&all);
    assert!(
        out.status.success(),
        "deformgen {all:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("the report is JSON")
}

fn refused(args: &[&str]) -> String {
    let out = deformgen(args);
    assert!(!out.status.success(), "deformgen {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into()
}

fn bundled(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets")
        .join(file)
}

/// The bundled rope task with a 20 cm rope, in `dir`.
fn short_rope_task(dir: &Path) -> PathBuf {
    let object = std::fs::read_to_string(bundled("objects/rope.toml"))
        .unwrap()
        .replace("length = 0.75", "length = 0.2");
    std::fs::write(dir.join("rope.toml"), object).unwrap();
    let task = std::fs::read_to_string(bundled("tasks/rope.toml"))
        .unwrap()
        .replace("../objects/rope.toml", "rope.toml");
    let path = dir.join("short-rope.toml");
    std::fs::write(&path, task).unwrap();
    path
}

/// Every measure of the report, flattened.
fn measures(report: &Value) -> Vec<&Value> {
    report["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s["measures"].as_array().unwrap())
        .collect()
}

#[test]
fn an_integrator_held_to_itself_agrees_exactly() {
    let report = short_rope_report(&[
        "--scene",
        "hang,lift,drop,push",
        "--candidate",
        "xpbd",
        "--reference",
        "xpbd",
    ]);
    let scenes: Vec<&str> = report["scenes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["scene"].as_str().unwrap())
        .collect();
    assert_eq!(scenes, ["hang", "lift", "drop", "push"]);
    let all = measures(&report);
    assert_eq!(all.len(), 6, "{report}");
    for m in &all {
        assert_eq!(m["gap"].as_f64(), Some(0.0), "{m}");
        assert_eq!(m["within"], true, "{m}");
    }
    assert_eq!(report["all_within"], true);
    // The scenes do something: the rope strains as it hangs and the fingers lift it.
    let hang = &report["scenes"][0];
    assert!(hang["strains"][0]["max"].as_f64().unwrap() > 0.01, "{hang}");
    let rise = all[3]["candidate"].as_f64().unwrap();
    assert!(rise > 0.08 && rise < 0.11, "lift rise {rise}");
}

#[test]
fn gaps_and_verdicts_follow_from_the_values() {
    let report = short_rope_report(&["--scene", "hang,lift", "--candidate", "pd"]);
    assert_eq!(report["candidate"], "pd");
    assert_eq!(report["candidate_substeps"], 64);
    assert_eq!(report["reference"], "phystwin");
    assert_eq!(report["reference_substeps"], 667);
    let all = measures(&report);
    for m in &all {
        let (c, r, gap) = (
            m["candidate"].as_f64().unwrap(),
            m["reference"].as_f64().unwrap(),
            m["gap"].as_f64().unwrap(),
        );
        assert!((gap - (c / r - 1.0).abs()).abs() < 1e-9, "{m}");
        let limit = m["bound"]["limit"].as_f64().unwrap();
        assert_eq!(m["within"], gap <= limit, "{m}");
    }
    let every = all.iter().all(|m| m["within"] == true);
    assert_eq!(report["all_within"], every);
    // pd holds the hanging rope's strains within 25 %, its reach within 2 % and the lift within 10 %.
    assert_eq!(all.len(), 4, "{report}");
    assert!(every, "{report}");
}

#[test]
fn scenes_an_object_does_not_allow_and_an_integrator_held_to_itself_are_refused() {
    let message = refused(&[
        "fidelity",
        "--task",
        "cloth",
        "--scene",
        "lift",
        "--candidate",
        "xpbd",
    ]);
    assert!(
        message.contains("scene lift") && message.contains("6 cm"),
        "{message}"
    );
    let message = refused(&["fidelity", "--task", "rope", "--scene", "sway"]);
    assert!(
        message.contains("hang") && message.contains("perturb"),
        "{message}"
    );
    let message = refused(&["fidelity", "--task", "rope", "--substeps", "0"]);
    assert!(message.contains("--substeps"), "{message}");
    let message = refused(&["fidelity", "--task", "no-such-task", "--scene", "hang"]);
    assert!(message.contains("no-such-task"), "{message}");
    // The toy's integrator is the reference: held to itself, nothing is measured.
    let message = refused(&["fidelity", "--task", "toy", "--scene", "hang"]);
    assert!(
        message.contains("the reference already") && message.contains("--candidate xpbd"),
        "{message}"
    );
}
