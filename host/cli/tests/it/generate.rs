//! `deformgen generate` and `merge` end to end on the rope task, at a small
//! image size and few states, read back with pyarrow, pandas, PyAV and mcap.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use crate::common::{Held, all_plugins, run_python, same_tree};

const SIZE: &str = "212x120";

fn deformgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .arg("--plugins")
        .arg(all_plugins())
        .output()
        .expect("run deformgen")
}

fn ok(args: &[&str]) -> String {
    checked(args, deformgen(args))
}

/// Runs a command that loads no plugin.
fn plain(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen");
    checked(args, out)
}

fn checked(args: &[&str], out: Output) -> String {
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "deformgen {args:?} failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// The arguments of a small rope run into `out`.
fn generate_args<'a>(out: &'a Path, states: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "generate", "--task", "rope", "--states", states, "--train", "2", "--test", "1", "--size",
        SIZE, "--quiet",
        // States 5 to 7 of the rope's default seed (1600): these tests need
        // three successes, and these three succeed with room to spare (with
        // the decay rate read as f32 too; state 3 does not).
        "--seed", "1605", "--out",
    ];
    args.push(out.to_str().unwrap());
    if !extra.contains(&"--workers") {
        args.extend(["--workers", "2"]);
    }
    args.extend_from_slice(extra);
    args
}

fn generate(out: &Path, states: &str, extra: &[&str]) -> String {
    ok(&generate_args(out, states, extra))
}

fn stats(run: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(run.join("stats.json")).unwrap()).unwrap()
}

#[test]
fn datasets_read_back_with_the_users_tools_and_shards_or_a_top_up_give_the_same() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let printed = generate(&whole, "3", &["--format", "lerobot-v3,lerobot-v21,mcap"]);
    assert!(printed.contains("3 of 3 episodes succeeded"), "{printed}");
    let figures = stats(&whole);
    assert_eq!(figures["synthesis_success_rate"], 1.0);
    // The images are the task's splats (its default), and the datasets say so.
    assert_eq!(figures["run"]["renderer"], "splat", "{figures}");
    for format in ["lerobot-v3", "lerobot-v21"] {
        let info = whole.join("train").join(format).join("meta/info.json");
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(info).unwrap()).unwrap();
        for camera in ["observation.images.front", "observation.images.wrist"] {
            let renderer = &info["features"][camera]["info"]["video.renderer"];
            assert_eq!(renderer, "splat", "{format} {camera}");
        }
    }
    let index = std::fs::read_to_string(whole.join("trajectories/index.jsonl")).unwrap();
    for line in index.lines() {
        let entry: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(
            entry["settled"], true,
            "warped onto the settled state: {entry}"
        );
    }
    assert_eq!(
        (figures["train"].as_u64(), figures["test"].as_u64()),
        (Some(2), Some(1))
    );
    for (split, episodes) in [("train", 2), ("test", 1)] {
        let root = whole.join(split);
        run_python(
            "check_datasets.py",
            &["v3", root.join("lerobot-v3").to_str().unwrap()],
        );
        run_python(
            "check_datasets.py",
            &["v21", root.join("lerobot-v21").to_str().unwrap()],
        );
        let count = episodes.to_string();
        run_python(
            "check_datasets.py",
            &["mcap", root.join("mcap").to_str().unwrap(), &count],
        );
        let checked = run_python(
            "check_datasets.py",
            &[
                "keypoints",
                root.join("lerobot-v3").to_str().unwrap(),
                root.join("mcap").to_str().unwrap(),
            ],
        );
        assert!(checked.contains("keypoints ok: 32 keypoints"), "{checked}");
        let index = std::fs::read_to_string(root.join("states/index.jsonl")).unwrap();
        assert_eq!(
            index.lines().count(),
            episodes,
            "the split's states are kept beside it"
        );
        assert_eq!(
            std::fs::read_dir(root.join("trajectories"))
                .unwrap()
                .count(),
            episodes
        );
    }

    // The test split is a held-out state set: its demonstration, played back
    // by the Python replay policy over iceoryx2, succeeds again on its state
    // in closed loop.
    let test = whole.join("test");
    let service = format!("deformgen/{}/policy", crate::common::unique("heldout"));
    let _policy = crate::common::Background::python(
        &[
            "-m",
            "deformgen_policy.replay",
            test.join("lerobot-v3").to_str().unwrap(),
            "--service",
            &service,
        ],
        "replaying",
    );
    let evaluated = plain(&[
        "eval",
        "--task",
        "rope",
        "--states",
        test.to_str().unwrap(),
        "--policy",
        &format!("iox2:{service}"),
        "--episodes",
        "1",
        "--size",
        SIZE,
        "--out",
        dir.path().join("eval").to_str().unwrap(),
    ]);
    assert!(
        evaluated.contains("1 of 1 episodes succeeded"),
        "{evaluated}"
    );

    // The frame at from_timestamp + timestamp is the one the renderer drew
    // (episode 1: the second in the shared video file).
    let render = |frame: &str, out: &Path| {
        let state = whole.join("train/states/state_000001.npy");
        let trajectory = whole.join("train/trajectories/traj_000001.npy");
        plain(&[
            "render",
            "--task",
            "rope",
            "--settle",
            "30",
            "--size",
            SIZE,
            "--frame",
            frame,
            "--state",
            state.to_str().unwrap(),
            "--trajectory",
            trajectory.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
    };
    // The other frame from the carry, the rope lifted on its way to the
    // clip, so that both cameras see something else there.
    let (same, other) = (dir.path().join("f150"), dir.path().join("f330"));
    render("150", &same);
    render("330", &other);
    for camera in ["front", "wrist"] {
        let printed = run_python(
            "check_datasets.py",
            &[
                "frame",
                whole.join("train/lerobot-v3").to_str().unwrap(),
                "1",
                "150",
                camera,
                same.join(format!("{camera}.png")).to_str().unwrap(),
                other.join(format!("{camera}.png")).to_str().unwrap(),
            ],
        );
        println!("{camera}: {printed}");
    }

    // Two shards, merged, equal the unsharded run episode for episode; the
    // first shard runs on one worker (its states settled one at a time
    // before warping, where the others settle two at once).
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| dir.path().join(format!("shard{i}")))
        .collect();
    for (i, shard) in shards.iter().enumerate() {
        let printed = generate(
            shard,
            "3",
            &[
                "--format",
                "lerobot-v3,lerobot-v21,mcap",
                "--shard",
                &format!("{i}/2"),
                "--workers",
                &(i + 1).to_string(),
            ],
        );
        assert!(printed.contains("deformgen merge"), "{printed}");
        assert!(!shard.join("train").exists());
    }
    let merged = dir.path().join("merged");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap()];
    args.extend(shards.iter().map(|s| s.to_str().unwrap()));
    plain(&args);
    for split in ["train", "test"] {
        same_tree(&whole.join(split), &merged.join(split));
    }

    // Merging one shard alone, or a shard twice, is refused and writes nothing.
    let lonely = dir.path().join("lonely");
    let out = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args([
            "merge",
            "--out",
            lonely.to_str().unwrap(),
            shards[0].to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("shard 1/2 is missing"));
    assert!(!lonely.exists());

    // One state cannot fill the splits: the run makes more, as the first
    // state's yield says (two more, within the limit of 3), and gives the
    // datasets of the run asked three states. Its states are copied from
    // that run's: their index lines are the same, wall times included.
    let topped = dir.path().join("topped");
    let formats = ["--format", "lerobot-v3,lerobot-v21,mcap"];
    let copy_from = ["--states-from", whole.to_str().unwrap()];
    generate(
        &topped,
        "1",
        &[&formats[..], &["--max-states", "3"], &copy_from].concat(),
    );
    let made = stats(&topped);
    assert_eq!(made["states_perturbed"], 3, "{made}");
    assert_eq!(made["run"]["max_states"], 3, "{made}");
    for split in ["train", "test"] {
        same_tree(&whole.join(split), &topped.join(split));
    }
    let index_of = |run: &Path| {
        let text = std::fs::read_to_string(run.join("states/index.jsonl")).unwrap();
        let mut lines: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        lines.sort_by_key(|l| l["index"].as_u64());
        lines
    };
    assert_eq!(index_of(&topped), index_of(&whole), "states not copied");
    // A raised limit extends the run (none is missing: none is made); a
    // lower one is other settings, and refused.
    // Nor is any warped again: its trajectory files are the same files.
    let states = crate::common::files(&topped.join("states"));
    let inode = |i: u64| {
        let file = topped.join(format!("trajectories/traj_{i:06}.npy"));
        std::os::unix::fs::MetadataExt::ino(&std::fs::metadata(file).unwrap())
    };
    let trajectories: Vec<u64> = (0..3).map(inode).collect();
    generate(
        &topped,
        "1",
        &[&formats[..], &["--max-states", "5"]].concat(),
    );
    assert_eq!(stats(&topped)["states_perturbed"], 3);
    assert_eq!(crate::common::files(&topped.join("states")), states);
    assert_eq!((0..3).map(inode).collect::<Vec<_>>(), trajectories);
    let lower = deformgen(&generate_args(
        &topped,
        "1",
        &[&formats[..], &["--max-states", "2"]].concat(),
    ));
    assert!(!lower.status.success());
    assert!(String::from_utf8_lossy(&lower.stderr).contains("other settings"));
}

#[test]
fn a_killed_run_resumes_with_no_episode_lost_or_doubled() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args(generate_args(&run, "3", &["--hold-after-episodes", "1"]))
        .arg("--plugins")
        .arg(all_plugins())
        .stderr(Stdio::piped());
    // Killed once the first episode is staged; the other worker may be
    // anywhere in its own.
    let mut held = Held::start(command, "generate: holding after 1 episodes");
    let staged = |run: &Path| {
        std::fs::read_dir(run.join("episodes"))
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().join("episode.json").exists())
            .count()
    };
    assert!(staged(&run) >= 1, "held after an episode was staged");
    held.child.kill().unwrap();
    held.child.wait().unwrap();
    assert!(
        !run.join("train").exists(),
        "no dataset before the run is done"
    );
    generate(&run, "3", &[]);
    let figures = stats(&run);
    let states = &figures["states"];
    assert_eq!(figures["episodes"], 3, "{figures}");
    let mut all: Vec<u64> = ["train", "test", "hard"]
        .iter()
        .flat_map(|k| {
            states[*k]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_u64().unwrap())
        })
        .collect();
    all.sort();
    assert_eq!(all, vec![0, 1, 2], "every state once: {figures}");
    run_python(
        "check_datasets.py",
        &["v3", run.join("train/lerobot-v3").to_str().unwrap()],
    );
    let folders = std::fs::read_dir(run.join("episodes")).unwrap().count();
    assert_eq!((folders, staged(&run)), (3, 3), "no partial episode left");
}

#[test]
fn bad_settings_are_refused_and_change_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let out = deformgen(&[
        "generate",
        "--task",
        "rope",
        "--format",
        "hdf5",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let message = String::from_utf8_lossy(&out.stderr);
    assert!(message.contains("unknown format `hdf5`"), "{message}");
    let out = deformgen(&[
        "generate",
        "--task",
        "rope",
        "--size",
        "100",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("WIDTHxHEIGHT"));
    let out = deformgen(&[
        "generate",
        "--task",
        "rope",
        "--states",
        "0",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("--states must be at least 1"));
    let out = deformgen(&[
        "generate",
        "--task",
        "rope",
        "--states",
        "100000000000",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("100000000000 states asked; a run holds at most 10000000"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for (extra, expected) in [
        (
            ["--max-states", "0", "--states", "1"],
            "is below --states 1",
        ),
        (
            ["--max-states", "9", "--shard", "0/2"],
            "a sharded run cannot use it",
        ),
        (
            ["--method", "src", "--states-from", "elsewhere"],
            "--states-from: method src perturbs no states",
        ),
        (
            ["--states", "1", "--states-from", "elsewhere"],
            "--states-from elsewhere: no states to copy there",
        ),
    ] {
        let args = [
            &["generate", "--task", "rope", "--out", run.to_str().unwrap()][..],
            &extra,
        ]
        .concat();
        let out = deformgen(&args);
        let message = String::from_utf8_lossy(&out.stderr).to_string();
        assert!(
            !out.status.success() && message.contains(expected),
            "{message}"
        );
    }
    assert!(!run.exists());

    generate(&run, "1", &["--method", "src"]);
    let before = std::fs::read(run.join("generate.json")).unwrap();
    let out = deformgen(&[
        "generate",
        "--task",
        "rope",
        "--method",
        "src",
        "--train",
        "3",
        "--out",
        run.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("holds a run with other settings"));
    assert_eq!(std::fs::read(run.join("generate.json")).unwrap(), before);
    // `src` is the source demonstration alone, a one-episode dataset.
    assert_eq!(stats(&run)["train"], 1);
    run_python(
        "check_datasets.py",
        &["v3", run.join("train/lerobot-v3").to_str().unwrap()],
    );
}

/// `--cameras none`: nothing is rendered, and the datasets hold state,
/// action and keypoints only (no video features, files or MCAP camera
/// topics), each still read by the users' tools; the keypoints are the
/// recorded particles at their indices, and the same task always picks
/// the same indices.
#[test]
fn a_run_without_cameras_writes_state_action_and_keypoints_only() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let made = crate::common::generate_source(
        &run,
        &[
            "--cameras",
            "none",
            "--format",
            "lerobot-v3,lerobot-v21,mcap",
        ],
    );
    assert!(
        made.status.success(),
        "{}",
        crate::common::output_text(&made)
    );
    let train = run.join("train");
    let v3 = train.join("lerobot-v3");
    let printed = run_python("check_datasets.py", &["v3", v3.to_str().unwrap()]);
    assert!(printed.contains("0 cameras"), "{printed}");
    run_python(
        "check_datasets.py",
        &["v21", train.join("lerobot-v21").to_str().unwrap()],
    );
    run_python(
        "check_datasets.py",
        &["mcap", train.join("mcap").to_str().unwrap(), "1"],
    );
    run_python(
        "check_datasets.py",
        &[
            "keypoints",
            v3.to_str().unwrap(),
            train.join("mcap").to_str().unwrap(),
        ],
    );
    assert!(!v3.join("videos").exists() && !train.join("lerobot-v21/videos").exists());
    let info = |root: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(root.join("meta/info.json")).unwrap())
            .unwrap()
    };
    // The same indices as a run with cameras (made by another process).
    let other = dir.path().join("other");
    let made = crate::common::generate_source(&other, &["--size", SIZE]);
    assert!(
        made.status.success(),
        "{}",
        crate::common::output_text(&made)
    );
    let picked = info(&v3)["keypoint_indices"].clone();
    assert_eq!(picked.as_array().unwrap().len(), 32);
    assert_eq!(
        picked,
        info(&other.join("train/lerobot-v3"))["keypoint_indices"]
    );
}

/// The staged episode's verdicts by rule.
fn staged_verdicts(run: &Path, state: u64) -> serde_json::Value {
    let file = run.join(format!("episodes/state_{state:06}/episode.json"));
    let meta: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    meta["outcome"]["success_by_rule"].clone()
}

#[test]
fn a_reference_check_judges_every_rule_and_a_killed_one_resumes_without_checking_twice() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let args = |extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = [
            "generate",
            "--task",
            "rope",
            "--states",
            "4",
            "--train",
            "2",
            "--test",
            "0",
            "--cameras",
            "none",
            "--seed",
            "1605",
            "--check",
            "phystwin:0.5",
            "--out",
        ]
        .map(String::from)
        .to_vec();
        args.push(run.to_string_lossy().into_owned());
        args.extend(extra.iter().map(|s| s.to_string()));
        args
    };
    // Checking the reference against itself is refused before anything is written.
    let same = deformgen(
        &[
            &args(&["--quiet"])[..],
            &["--integrator".into(), "phystwin".into()],
        ]
        .concat()
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>(),
    );
    assert!(!same.status.success());
    let message = String::from_utf8_lossy(&same.stderr);
    assert!(
        message.contains("integrator is phystwin already"),
        "{message}"
    );
    assert!(!run.exists(), "nothing written");
    // Killed once the first of the two chosen episodes is checked (one
    // worker: the other is not begun).
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args(args(&[
            "--quiet",
            "--workers",
            "1",
            "--hold-after-checks",
            "1",
        ]))
        .arg("--plugins")
        .arg(all_plugins())
        .stderr(Stdio::piped());
    let mut held = Held::start(command, "generate: holding after 1 checks");
    let checks = |run: &Path| crate::common::files(&run.join("reference_check"));
    let first = checks(&run);
    assert_eq!(first.len(), 1, "{first:?}");
    let first_file = run.join("reference_check").join(&first[0]);
    let first_bytes = std::fs::read(&first_file).unwrap();
    held.child.kill().unwrap();
    held.child.wait().unwrap();
    assert!(!run.join("stats.json").exists());
    // The rerun checks the other one only (its simulators on both
    // workers' threads: the same bits as on one).
    let printed = ok(&args(&["--progress-json", "--workers", "2"])
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    let checked = printed
        .lines()
        .filter(|l| l.contains(r#""event":"advanced""#) && l.contains(r#""stage":"check""#))
        .count();
    assert_eq!(checked, 1, "{printed}");
    assert_eq!(checks(&run).len(), 2);
    assert_eq!(
        std::fs::read(&first_file).unwrap(),
        first_bytes,
        "not checked again"
    );
    let summary = &stats(&run)["reference_check"];
    assert_eq!(summary["chosen"], 2, "{summary}");
    assert_eq!(summary["episodes"], 2, "{summary}");
    assert_eq!(summary["integrator"], "xpbd");
    assert_eq!(summary["reference"], "phystwin");
    let p50 = summary["chamfer_of_extent"]["p50"].as_f64().unwrap();
    let max = summary["chamfer_of_extent"]["max"].as_f64().unwrap();
    assert!(p50 > 0.0 && p50 <= max && max.is_finite(), "{summary}");
    for name in checks(&run) {
        let name = name.display().to_string();
        let text = std::fs::read_to_string(run.join("reference_check").join(&name)).unwrap();
        let check: serde_json::Value = serde_json::from_str(&text).unwrap();
        let state = check["state"].as_u64().unwrap();
        // The run's integrator, executed again, gives the verdicts the
        // recorded episode has, under every rule of the task.
        let recorded = staged_verdicts(&run, state);
        assert_eq!(check["run"]["success_by_rule"], recorded, "{name}");
        let rules = recorded.as_object().unwrap();
        assert!(rules.len() >= 3, "every rope rule: {recorded}");
        let reference = check["reference"]["success_by_rule"].as_object().unwrap();
        assert_eq!(
            reference.keys().collect::<Vec<_>>(),
            rules.keys().collect::<Vec<_>>(),
            "{name}"
        );
        assert_eq!(check["reference"]["integrator"], "phystwin");
        // Frames 0, 30, 60, ... and the last of the warped trajectory.
        let length = check["run"]["frames"].as_u64().unwrap() as usize;
        assert!(length > 300, "{name}: the whole trajectory ran");
        let frames = check["frames"].as_array().unwrap();
        assert_eq!(
            frames.len(),
            (length - 1) / 30 + 1 + usize::from(!(length - 1).is_multiple_of(30)),
            "{name}"
        );
        assert_eq!(
            check["reference"]["frames"], check["run"]["frames"],
            "{name}"
        );
        assert!(
            frames.iter().all(|f| f["of_extent"]
                .as_f64()
                .is_some_and(|d| d.is_finite() && d >= 0.0)),
            "{name}"
        );
        for rule in rules.keys() {
            assert!(
                summary["agreement_by_rule"][rule].is_number(),
                "{rule}: {summary}"
            );
        }
    }
}
