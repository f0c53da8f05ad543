//! `deformgen experiment` as a user runs it, tiny: two methods on the
//! rope, one training demonstration each, one state per suite, a few
//! training steps. The table is complete; a rerun does nothing; other
//! settings are refused, methods added at the end extend it; an external policy joins the table as a row and
//! gives what the same checkpoint gave inside the experiment; bad input is
//! refused with what was wrong; on Ray, its stages as tasks, the table is
//! the same; the image policy runs the same stages on both cameras; a table
//! of a run half done says what is missing.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, MutexGuard, OnceLock};

use crate::common::{Background, all_plugins, deformgen, output_text as text, python, unique};

/// The plugin libraries the tests built, as an argument.
fn plugins() -> &'static str {
    all_plugins().to_str().expect("a UTF-8 target folder")
}

/// The arguments of the tiny experiment into `out`, with `extra`.
fn experiment_args<'a>(out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "experiment",
        "--task",
        "rope",
        "--methods",
        "src,dg",
        "--train",
        "1",
        "--test",
        "1",
        "--test-others",
        "0",
        "--states-per-demo",
        "2",
        "--steps",
        "40",
        "--batch",
        "16",
        "--threads",
        "1",
        "--workers",
        "2",
        "--out",
        out,
        "--plugins",
        plugins(),
    ];
    args.extend_from_slice(extra);
    args
}

/// The tiny experiment, run once per test binary; its folder and first
/// output, with a guard: the tests that run it again or add to it take
/// turns, so none sees another's writes mid-way.
fn experiment() -> (MutexGuard<'static, ()>, &'static (PathBuf, String)) {
    static TURN: Mutex<()> = Mutex::new(());
    let turn = TURN.lock().unwrap_or_else(|e| e.into_inner());
    (turn, tiny_experiment())
}

fn tiny_experiment() -> &'static (PathBuf, String) {
    static RUN: OnceLock<(PathBuf, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny");
        let _ = std::fs::remove_dir_all(&out);
        let run = deformgen(&experiment_args(out.to_str().unwrap(), &[]));
        assert!(run.status.success(), "{}", text(&run));
        (out, text(&run))
    })
}

fn table(root: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(root.join("table.json")).unwrap()).unwrap()
}

/// The `key` of every entry of the table's list `list`.
fn names<'a>(table: &'a serde_json::Value, list: &str, key: &str) -> Vec<&'a str> {
    table[list]
        .as_array()
        .unwrap()
        .iter()
        .map(|entry| entry[key].as_str().unwrap())
        .collect()
}

fn suite_states(table: &serde_json::Value, suite: &str) -> u64 {
    table["suites"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["suite"] == suite)
        .unwrap_or_else(|| panic!("no suite {suite} in {table}"))["states"]
        .as_u64()
        .unwrap()
}

#[test]
fn a_tiny_experiment_writes_a_complete_table_and_a_rerun_does_nothing() {
    let (_turn, (root, output)) = experiment();
    let table = table(root);
    let rows = table["rows"].as_array().unwrap();
    // The trained rows first (an external one may follow, added by another test).
    let rows: Vec<&serde_json::Value> = rows.iter().filter(|r| r["trained"] == true).collect();
    let labels: Vec<&str> = rows.iter().map(|r| r["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["src", "dg"], "{output}");
    assert_eq!(suite_states(&table, "dg-test"), 1);
    assert_eq!(
        suite_states(&table, "smg-test"),
        0,
        "no SMG* states were asked"
    );
    for row in &rows {
        assert_eq!(row["training"]["demos"], 1, "{row}");
        for suite in ["dg-test", "smg-test", "hard"] {
            let states = suite_states(&table, suite);
            match row["cells"].get(suite) {
                Some(cell) => assert_eq!(cell["n"].as_u64(), Some(states), "{row}"),
                None => assert_eq!(states, 0, "{} was not evaluated on {suite}", row["label"]),
            }
        }
    }
    assert_eq!(
        rows[1]["paper"]["dg-test"], 90.5,
        "the paper's DG figure on the rope"
    );
    let markdown = std::fs::read_to_string(root.join("table.md")).unwrap();
    assert!(markdown.contains("empty suite"), "{markdown}");
    assert!(markdown.contains("train dg"), "stage times: {markdown}");
    let stages = ["generate suite-dg", "generate src", "generate dg", "suites"];
    for stage in stages {
        assert!(output.contains(stage) || stage == "suites", "{output}");
    }
    // A rerun finds every stage done and leaves every file as it was.
    let files = ["table.json", "table.md", "stages.json", "experiment.json"];
    let read = || files.map(|f| std::fs::read_to_string(root.join(f)).unwrap());
    let before = read();
    let rerun = deformgen(&experiment_args(root.to_str().unwrap(), &[]));
    assert!(rerun.status.success(), "{}", text(&rerun));
    assert!(
        text(&rerun).contains("every stage is done already"),
        "{}",
        text(&rerun)
    );
    for ((file, before), after) in files.iter().zip(before).zip(read()) {
        assert_eq!(before, after, "a rerun changed {file}");
    }
}

#[test]
fn a_rerun_with_other_settings_is_refused_and_nothing_is_touched() {
    let (_turn, (root, _)) = experiment();
    let settings = std::fs::read(root.join("experiment.json")).unwrap();
    let ledger = std::fs::read(root.join("stages.json")).unwrap();
    let args: Vec<&str> = experiment_args(root.to_str().unwrap(), &[])
        .into_iter()
        .map(|a| if a == "40" { "41" } else { a })
        .collect();
    let run = deformgen(&args);
    assert!(!run.status.success());
    let message = text(&run);
    assert!(
        message.contains("other settings") && message.contains("steps: 40 there, 41 given"),
        "{message}"
    );
    assert_eq!(
        std::fs::read(root.join("experiment.json")).unwrap(),
        settings
    );
    assert_eq!(std::fs::read(root.join("stages.json")).unwrap(), ledger);
}

#[test]
fn an_external_policy_joins_the_table_with_what_the_same_checkpoint_gave() {
    let (_turn, (root, _)) = experiment();
    let service = format!("deformgen/{}/policy", unique("external"));
    let checkpoint = root.join("policies/dg");
    let mut serve = std::process::Command::new(env!("CARGO_BIN_EXE_deformgen"));
    serve.args(["policy", "serve", "--checkpoint"]);
    serve.arg(&checkpoint).args(["--service", &service]);
    let _server = Background::start(serve, "serving");
    let suite = root.join("suites/dg-test");
    let policy = format!("iox2:{service}");
    let args = [
        "experiment",
        "eval",
        "--suite",
        suite.to_str().unwrap(),
        "--policy",
        &policy,
        "--as",
        "served-dg",
        "--cameras",
        "none",
        "--replan",
        "1",
        "--workers",
        "1",
    ];
    let run = deformgen(&args);
    assert!(run.status.success(), "{}", text(&run));
    let table = table(root);
    let rows = table["rows"].as_array().unwrap();
    let row = |label: &str| rows.iter().find(|r| r["label"] == label).cloned();
    let external = row("served-dg").expect("the external row");
    assert_eq!(external["trained"], false);
    let inside = row("dg").unwrap();
    assert_eq!(external["cells"]["dg-test"], inside["cells"]["dg-test"]);
    let episodes = |label: &str| -> Vec<serde_json::Value> {
        let path = root
            .join("evals")
            .join(label)
            .join("dg-test/episodes.jsonl");
        std::fs::read_to_string(path)
            .unwrap()
            .lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                v["wall_s"] = 0.into();
                v["policy_s"] = 0.into();
                v
            })
            .collect()
    };
    assert_eq!(
        episodes("served-dg"),
        episodes("dg"),
        "the same policy on the same state"
    );
    let again = deformgen(&args);
    assert!(again.status.success(), "{}", text(&again));
    assert!(text(&again).contains("done already"), "{}", text(&again));
}

#[test]
fn a_data_run_asked_with_another_command_runs_again_and_what_needs_it_follows() {
    let (_turn, (root, _)) = experiment();
    let cells = |table: &serde_json::Value| -> Vec<serde_json::Value> {
        let rows = table["rows"].as_array().unwrap();
        rows.iter()
            .filter(|r| r["trained"] == true)
            .map(|r| r["cells"].clone())
            .collect()
    };
    let before = cells(&table(root));
    // As an experiment made before the top-up recorded DG's data run.
    let ledger_file = root.join("stages.json");
    let mut ledger: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ledger_file).unwrap()).unwrap();
    let record = ledger
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|r| r["stage"] == "generate dg")
        .unwrap();
    let command = record["command"].as_array_mut().unwrap();
    let at = command.iter().position(|a| a == "--max-states").unwrap();
    command.drain(at..at + 2);
    std::fs::write(&ledger_file, ledger.to_string()).unwrap();
    let rerun = deformgen(&experiment_args(root.to_str().unwrap(), &[]));
    assert!(rerun.status.success(), "{}", text(&rerun));
    let said = text(&rerun);
    for stage in ["generate dg:", "train dg:", "eval dg on dg-test:"] {
        assert!(said.contains(stage), "{stage} was not run again: {said}");
    }
    for stage in ["generate src:", "train src:", "eval src on dg-test:"] {
        assert!(!said.contains(stage), "{stage} ran again: {said}");
    }
    // The same data, so the same policy and the same verdicts.
    assert_eq!(cells(&table(root)), before);
}

#[test]
fn a_table_of_the_stages_done_so_far_shows_what_is_missing() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny-partial");
    let _ = std::fs::remove_dir_all(&out);
    let dir = out.to_str().unwrap();
    // Every policy repeated with a further seed.
    let args = |extra: &[&'static str]| {
        let mut more = vec!["--more-seeds", "3"];
        more.extend_from_slice(extra);
        experiment_args(dir, &more)
            .iter()
            .map(|a| a.to_string())
            .collect::<Vec<_>>()
    };
    let run = |extra: &[&'static str]| {
        let args = args(extra);
        deformgen(&args.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let refused = run(&["--table"]);
    assert!(
        !refused.status.success(),
        "a table of no experiment was written"
    );
    assert!(
        text(&refused).contains("holds no experiment"),
        "{}",
        text(&refused)
    );
    assert!(!out.exists(), "the refused table wrote {dir}");

    for stage in ["generate src", "train src seed 3"] {
        let done = run(&["--only", stage]);
        assert!(done.status.success(), "{stage}: {}", text(&done));
    }
    let trained: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("policies/src-seed3/train.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(trained["settings"]["seed"], 3, "{trained}");
    let partial = run(&["--table"]);
    assert!(partial.status.success(), "{}", text(&partial));
    assert!(
        !text(&partial).contains("every stage is done already"),
        "{}",
        text(&partial)
    );
    let table = table(&out);
    let rows = table["rows"].as_array().unwrap();
    let labels: Vec<&str> = rows.iter().map(|r| r["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["src", "src seed 3", "dg", "dg seed 3"], "{table}");
    assert_eq!(rows[0]["training"]["demos"], 1, "{table}");
    assert_eq!(rows[1]["repeats"], "src", "{table}");
    assert!(rows[2]["training"].is_null(), "{table}");
    assert!(
        rows.iter()
            .all(|r| r["cells"].as_object().unwrap().is_empty())
    );
    let stages = names(&table, "stages", "stage");
    assert_eq!(stages, ["generate src", "train src seed 3"]);
    let markdown = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(
        markdown.contains("| dg | not generated yet |"),
        "{markdown}"
    );
    assert!(markdown.contains("suite not built yet"), "{markdown}");
    assert!(!markdown.contains("empty suite"), "{markdown}");
}

#[test]
fn methods_added_at_the_end_extend_the_experiment_and_keep_what_is_done() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny-extended");
    let _ = std::fs::remove_dir_all(&out);
    let dir = out.to_str().unwrap();
    let with_methods = |methods: &'static str, extra: &[&'static str]| {
        let args: Vec<&str> = experiment_args(dir, extra)
            .into_iter()
            .map(|a| if a == "src,dg" { methods } else { a })
            .collect();
        deformgen(&args)
    };
    let first = with_methods("src,dg", &["--only", "generate src"]);
    assert!(first.status.success(), "{}", text(&first));
    let ledger = std::fs::read(out.join("stages.json")).unwrap();
    let methods = || -> serde_json::Value {
        let settings = std::fs::read_to_string(out.join("experiment.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&settings).unwrap()["methods"].clone()
    };

    // A method dropped, or put first, is another experiment.
    for other in ["src", "dg-star,src,dg"] {
        let refused = with_methods(other, &["--table"]);
        assert!(!refused.status.success(), "--methods {other} was accepted");
        assert!(
            text(&refused).contains("other settings"),
            "{}",
            text(&refused)
        );
        assert_eq!(methods(), serde_json::json!(["src", "dg"]));
    }

    // One added at the end joins it: what was done stays done.
    let extended = with_methods("src,dg,dg-star", &["--table"]);
    assert!(extended.status.success(), "{}", text(&extended));
    assert_eq!(methods(), serde_json::json!(["src", "dg", "dg-star"]));
    assert_eq!(std::fs::read(out.join("stages.json")).unwrap(), ledger);
    let table = table(&out);
    let labels = names(&table, "rows", "label");
    assert_eq!(labels, ["src", "dg", "dg-star"], "{table}");
    let stages = names(&table, "stages", "stage");
    assert_eq!(stages, ["generate src"], "{table}");
    let again = with_methods("src,dg,dg-star", &["--only", "generate src"]);
    assert!(again.status.success(), "{}", text(&again));
    assert!(!text(&again).contains("generate src:"), "{}", text(&again));
    assert_eq!(std::fs::read(out.join("stages.json")).unwrap(), ledger);
}

#[test]
fn bad_input_is_refused_with_what_was_wrong() {
    let (_turn, (root, _)) = experiment();
    let missing = root.join("suites/nowhere");
    let suite = root.join("suites/dg-test");
    let cases: [(Vec<String>, &str); 7] = [
        (
            ["experiment", "eval", "--suite", missing.to_str().unwrap()]
                .into_iter()
                .chain(["--policy", "iox2:x/y", "--as", "mine"])
                .map(String::from)
                .collect(),
            "is not a suite of an experiment",
        ),
        (
            [
                "experiment",
                "eval",
                "--suite",
                root.join("suites/dg-test").to_str().unwrap(),
            ]
            .into_iter()
            .chain(["--policy", "iox2:x/y", "--as", "dg"])
            .map(String::from)
            .collect(),
            "is one of the experiment's own policies",
        ),
        (
            experiment_args("unused", &[])
                .into_iter()
                .map(String::from)
                .map(|a| if a == "src,dg" { "src,rigid".into() } else { a })
                .collect(),
            "the methods are src, smg-star, dg-star and dg",
        ),
        (
            experiment_args("unused", &[])
                .into_iter()
                .map(String::from)
                .map(|a| if a == "src,dg" { "dg,dg".into() } else { a })
                .collect(),
            "names dg twice",
        ),
        (
            experiment_args("unused", &["--more-seeds", "0"])
                .into_iter()
                .map(String::from)
                .collect(),
            "--more-seeds 0: give seeds other than --seed 0",
        ),
        (
            experiment_args("unused", &["--images", "video"])
                .into_iter()
                .map(String::from)
                .collect(),
            "--images video is for --policy image",
        ),
        (
            ["experiment", "eval", "--suite", suite.to_str().unwrap()]
                .into_iter()
                .chain(["--policy", "iox2:x/y", "--as", "mine"])
                .chain(["--cameras", "none", "--images", "video"])
                .map(String::from)
                .collect(),
            "--cameras none renders no images",
        ),
    ];
    for (args, expected) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = deformgen(&args);
        assert!(!run.status.success(), "{args:?} was accepted");
        assert!(text(&run).contains(expected), "{args:?}: {}", text(&run));
    }
    assert!(
        !Path::new("unused").exists(),
        "a refused experiment wrote its folder"
    );
}

#[test]
fn the_experiment_on_ray_gives_the_same_table_as_without() {
    let (_turn, (root, _)) = experiment();
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny-ray");
    let _ = std::fs::remove_dir_all(&out);
    // The same experiment, its stages as Ray tasks on a local cluster of
    // two CPUs, each after the stages it needs; the table then on the driver.
    let args = experiment_args(out.to_str().unwrap(), &[]);
    let run = Command::new(python())
        .args([
            "-m",
            "deformgen_policy.ray",
            "experiment",
            "--address",
            "local",
        ])
        .args([
            "--num-cpus",
            "2",
            "--deformgen",
            env!("CARGO_BIN_EXE_deformgen"),
            "--",
        ])
        .args(&args[1..])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", text(&run));
    let (ray, whole) = (table(&out), table(root));
    // The experiment's own rows (another test may have added an external one).
    let own = |t: &serde_json::Value| -> Vec<serde_json::Value> {
        t["rows"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["label"] == "src" || r["label"] == "dg")
            .cloned()
            .collect()
    };
    assert_eq!(own(&ray).len(), 2, "{ray}");
    assert_eq!(own(&ray), own(&whole), "{ray} against {whole}");
    assert_eq!(ray["suites"], whole["suites"]);
    let stages = |t: &serde_json::Value| -> Vec<String> {
        let mut names: Vec<String> = t["stages"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["stage"].as_str().unwrap().to_string())
            .filter(|name| {
                !name.starts_with("eval ") || name.contains(" src ") || name.contains(" dg ")
            })
            .collect();
        names.sort();
        names
    };
    assert_eq!(stages(&ray), stages(&whole));

    // One stage alone: an unknown one is refused with the list, and one
    // whose prerequisites are not done says which.
    let fresh = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny-only");
    let _ = std::fs::remove_dir_all(&fresh);
    let only = |stage: &str| {
        deformgen(&experiment_args(
            fresh.to_str().unwrap(),
            &["--only", stage],
        ))
    };
    let unknown = only("train nobody");
    assert!(!unknown.status.success());
    assert!(
        text(&unknown).contains("has no stage `train nobody`; its stages: generate suite-dg"),
        "{}",
        text(&unknown)
    );
    let early = only("train dg");
    assert!(!early.status.success());
    assert!(
        text(&early).contains("stage `train dg` needs generate dg done first"),
        "{}",
        text(&early)
    );
}

#[test]
fn an_image_experiment_trains_on_both_cameras_and_evaluates_with_them() {
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("experiment-tiny-image");
    let _ = std::fs::remove_dir_all(&out);
    // Only 1 Src: the image path from the datasets' videos through training
    // to evaluation with rendered observations, not the comparison.
    let args: Vec<&str> = experiment_args(out.to_str().unwrap(), &["--policy", "image"])
        .into_iter()
        .map(|a| match a {
            "src,dg" => "src",
            "40" => "4",
            a => a,
        })
        .collect();
    let run = deformgen(&args);
    assert!(run.status.success(), "{}", text(&run));
    let info: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("data/src/train/lerobot-v3/meta/info.json")).unwrap(),
    )
    .unwrap();
    for camera in ["front", "wrist"] {
        let feature = &info["features"][format!("observation.images.{camera}")];
        assert_eq!(feature["dtype"], "video", "{camera} in {info}");
    }
    let config: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("policies/src/config.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(config["policy"], "image");
    assert!(
        config["observation_keys"]
            .as_array()
            .unwrap()
            .contains(&"observation.images.wrist".into()),
        "{config}"
    );
    // The served image policy fails an episode whose observations carry no
    // images, so none failing means every observation had both cameras.
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("evals/src/dg-test/summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["episodes"], 1, "{summary}");
    assert_eq!(summary["policy_failures"], 0, "{summary}");
    let markdown = std::fs::read_to_string(out.join("table.md")).unwrap();
    assert!(markdown.contains("rope, image policy"), "{markdown}");
}
