//! The Ray launcher (`python -m deformgen_policy.ray`) on local Ray clusters
//! that each test starts and stops (usage statistics and dashboard off, a
//! bounded object store): sharded `generate` equals the unsharded run file
//! by file, with a shard's worker killed too; a shard that always fails is
//! reported with its error and the others are kept; sharded `eval` merges
//! to the unsharded summary; and a simulated two-node cluster runs shards
//! on both nodes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, OnceLock};

use crate::common::{Background, all_plugins, output_text, python, same_tree, unique};

/// One Ray cluster at a time on this machine: the tests take turns.
static ONE_CLUSTER: Mutex<()> = Mutex::new(());

const BIN: &str = env!("CARGO_BIN_EXE_deformgen");

/// A small rope `generate` (no cameras) of `states` states into `out`.
fn generate_args(out: &Path, states: &str) -> Vec<String> {
    [
        "--task",
        "rope",
        "--states",
        states,
        "--train",
        "2",
        "--test",
        "1",
        "--cameras",
        "none",
        // States 5 to 8 of the rope's default seed (1600), which succeed.
        "--seed",
        "1605",
        "--quiet",
        "--plugins",
        all_plugins().to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]
    .map(String::from)
    .to_vec()
}

/// The unsharded run of 4 states that the sharded ones must equal, made once.
fn unsharded() -> &'static Path {
    static RUN: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, path) = RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("whole");
        let mut args = vec!["generate".to_string()];
        args.extend(generate_args(&out, "4"));
        args.extend(["--workers", "2"].map(String::from));
        let run = Command::new(BIN).args(&args).output().unwrap();
        assert!(run.status.success(), "{}", output_text(&run));
        (dir, out)
    });
    path
}

/// Runs the launcher's `command` with `own` options, on a local cluster of
/// two CPUs, and `passthrough` after `--`.
fn launch(command: &str, own: &[&str], passthrough: &[String]) -> Output {
    let _turn = ONE_CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    Command::new(python())
        .args(["-m", "deformgen_policy.ray", command, "--address", "local"])
        .args(["--num-cpus", "2", "--deformgen", BIN])
        .args(own)
        .arg("--")
        .args(passthrough)
        .output()
        .expect("run the launcher (set DEFORMGEN_PYTHON to a Python with ray and the package)")
}

fn ray_report(out: &Path) -> serde_json::Value {
    let path = PathBuf::from(format!("{}.shards/ray-run.json", out.display()));
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn same_datasets(a: &Path, b: &Path) {
    for split in ["train", "test"] {
        same_tree(&a.join(split), &b.join(split));
    }
}

#[test]
fn sharded_generate_over_ray_equals_the_unsharded_run() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sharded");
    let run = launch("generate", &["--shards", "4"], &generate_args(&out, "4"));
    let said = output_text(&run);
    assert!(run.status.success(), "{said}");
    same_datasets(unsharded(), &out);
    assert!(said.contains("4 of 4 episodes succeeded"), "{said}");
    // One bar for the whole run, fed by the shards, ends complete.
    assert!(
        said.contains("8/8 steps, 4 episodes, 4 successes, 4/4 shards"),
        "{said}"
    );
    let report = ray_report(&out);
    let shards = report["shards"].as_array().unwrap();
    assert_eq!(shards.len(), 4);
    assert!(shards.iter().all(|s| s["attempt"] == 1), "{report}");

    // The run is there: a second launch into it is refused and changes nothing.
    let again = launch("generate", &["--shards", "4"], &generate_args(&out, "4"));
    assert!(!again.status.success());
    assert!(
        output_text(&again).contains("holds a finished generate run"),
        "{}",
        output_text(&again)
    );
    same_datasets(unsharded(), &out);
}

#[test]
fn a_killed_shard_worker_is_rerun_and_the_output_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("killed");
    // Shard 1's first attempt holds after its first episode, and its Ray
    // worker is killed there; Ray reruns the shard, which resumes.
    let run = launch(
        "generate",
        &["--shards", "4", "--test-kill-shard", "1"],
        &generate_args(&out, "4"),
    );
    assert!(run.status.success(), "{}", output_text(&run));
    same_datasets(unsharded(), &out);
    let report = ray_report(&out);
    let attempts: Vec<u64> = report["shards"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["attempt"].as_u64().unwrap())
        .collect();
    assert_eq!(attempts, [1, 2, 1, 1], "{report}");
}

#[test]
fn a_shard_that_always_fails_is_reported_and_the_others_are_kept() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("failing");
    let run = launch(
        "generate",
        &[
            "--shards",
            "2",
            "--max-retries",
            "1",
            "--test-fail-shard",
            "1",
        ],
        &generate_args(&out, "2"),
    );
    let said = output_text(&run);
    assert!(!run.status.success(), "{said}");
    assert!(said.contains("shard 1/2 failed after 2 attempts"), "{said}");
    // The shard's own error, from its standard error's tail.
    assert!(said.contains("--workers must be at least 1"), "{said}");
    let shards = PathBuf::from(format!("{}.shards", out.display()));
    assert!(shards.join("shard-0-of-2").join("generate.json").exists());
    assert!(!shards.join("shard-1-of-2").exists());
    assert!(!out.exists(), "nothing is merged when a shard failed");
}

#[test]
fn sharded_eval_over_ray_merges_to_the_unsharded_summary() {
    let run = unsharded();
    let dir = tempfile::tempdir().unwrap();
    // Four states and a replay of the two training episodes: episodes 0 and
    // 1 replay their own state's demonstration, 2 and 3 another's.
    let replay = format!(
        "{} -m deformgen_policy.replay {} --service {{service}}",
        python(),
        run.join("train/lerobot-v3").display()
    );
    let eval_args = |out: &Path| -> Vec<String> {
        let states = run.join("states");
        [
            "--task",
            "rope",
            "--states",
            states.to_str().unwrap(),
            "--cameras",
            "none",
            "--replan",
            "10",
            // 480 policy frames, the demonstrations' length, where the
            // released protocol runs 900: what is merged is the same.
            "--protocol",
            "default",
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec()
    };
    // The unsharded run: plain `eval` against one replay server.
    let whole = dir.path().join("whole");
    let service = unique("ray-eval");
    let dataset = run.join("train/lerobot-v3");
    let _server = Background::python(
        &[
            "-m",
            "deformgen_policy.replay",
            dataset.to_str().unwrap(),
            "--service",
            &service,
        ],
        "replaying",
    );
    let mut args = vec!["eval".to_string()];
    args.extend(eval_args(&whole));
    args.extend([
        "--policy".into(),
        format!("iox2:{service}"),
        "--workers".into(),
        "2".into(),
    ]);
    let done = Command::new(BIN).args(&args).output().unwrap();
    assert!(done.status.success(), "{}", output_text(&done));
    // Two shards on Ray, each with its own replay server beside it.
    let shards = dir.path().join("sharded");
    let done = launch(
        "eval",
        &["--shards", "2", "--policy-cmd", &replay],
        &eval_args(&shards),
    );
    assert!(done.status.success(), "{}", output_text(&done));
    let summary = |dir: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
    };
    let (a, b) = (summary(&whole), summary(&shards));
    for key in [
        "task",
        "episodes_requested",
        "episodes",
        "successes",
        "success_rate",
        "wilson_95",
        "success_by_rule",
        "policy_failures",
        "frames",
        "protocol",
    ] {
        assert_eq!(a[key], b[key], "{key}: {a} against {b}");
    }
    assert_eq!(a["episodes"], 4);
    let outcomes = |dir: &Path| -> Vec<(u64, bool)> {
        std::fs::read_to_string(dir.join("episodes.jsonl"))
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
            .map(|v| {
                (
                    v["episode"].as_u64().unwrap(),
                    v["success"].as_bool().unwrap(),
                )
            })
            .collect()
    };
    let mut unsharded_outcomes = outcomes(&whole);
    unsharded_outcomes.sort();
    assert_eq!(outcomes(&shards), unsharded_outcomes);
    // Bad merges and shards are refused, naming what is wrong.
    let lone = PathBuf::from(format!("{}.shards/shard-0-of-2", shards.display()));
    let refused = |args: &[&str], says: &str| {
        let run = Command::new(BIN).args(args).output().unwrap();
        assert!(!run.status.success());
        assert!(output_text(&run).contains(says), "{}", output_text(&run));
    };
    let nowhere = dir.path().join("nowhere");
    let (lone, nowhere_s) = (lone.to_str().unwrap(), nowhere.to_str().unwrap());
    refused(
        &["eval-merge", "--out", nowhere_s, lone],
        "shard 1/2 is missing",
    );
    refused(
        &["eval-merge", "--out", nowhere_s, lone, lone],
        "given twice",
    );
    refused(
        &["eval-merge", "--out", shards.to_str().unwrap(), lone],
        "already holds an evaluation",
    );
    assert!(!nowhere.exists());
    let mut empty = vec!["eval".to_string()];
    empty.extend(eval_args(&nowhere));
    empty.extend(
        [
            "--policy",
            "iox2:nobody",
            "--episodes",
            "2",
            "--shard",
            "3/4",
        ]
        .map(String::from),
    );
    let empty: Vec<&str> = empty.iter().map(String::as_str).collect();
    refused(&empty, "shard 3/4 has no episode of the 2 asked for");
    // The replay succeeds on its own states: the comparison is of a real mix.
    assert!(
        unsharded_outcomes[0].1 && unsharded_outcomes[1].1,
        "{unsharded_outcomes:?}"
    );
}

#[test]
fn a_two_node_cluster_runs_shards_on_both_nodes() {
    let _turn = ONE_CLUSTER.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("two-nodes");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/python/ray_two_nodes.py");
    let mut args: Vec<String> = ["--", "--shards", "2", "--deformgen", BIN, "--"]
        .map(String::from)
        .to_vec();
    args.extend(generate_args(&out, "2"));
    let run = Command::new(python())
        .arg(&script)
        .args(&args)
        .output()
        .unwrap();
    let said = output_text(&run);
    assert!(run.status.success(), "{said}");
    let line = said.lines().find(|l| l.starts_with("{\"nodes\"")).unwrap();
    let placed: serde_json::Value = serde_json::from_str(line).unwrap();
    assert_eq!(placed["shards"], 2, "{said}");
    assert_eq!(placed["nodes"].as_array().unwrap().len(), 2, "{said}");
    assert!(out.join("stats.json").exists());
}
