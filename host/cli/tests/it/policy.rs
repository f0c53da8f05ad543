//! Closed-loop evaluation against real policy servers: the Python
//! `deformgen_policy` package over iceoryx2 (with the pip package
//! `iceoryx2`), and an OpenPI-protocol websocket server built on
//! `openpi-client`'s msgpack helpers. Servers that are missing, die, hang,
//! answer bad actions or mirror the payloads wrongly.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use crate::common::{
    Background, WORKSPACE, deformgen, generate_source, output_text as text, unique,
};
use deformgen::record::video::VideoRoundTrip;

const SIZE: &str = "212x120";

/// The source demo recorded as a one-episode LeRobot dataset, made once.
fn source_dataset() -> &'static Path {
    static DATASET: OnceLock<PathBuf> = OnceLock::new();
    DATASET.get_or_init(|| {
        let out = Path::new(WORKSPACE).join("target/policy-tests/source");
        let _ = std::fs::remove_dir_all(&out);
        let run = generate_source(&out, &["--size", SIZE]);
        assert!(run.status.success(), "{}", text(&run));
        out.join("train/lerobot-v3")
    })
}

fn replay_server(args: &[&str]) -> Background {
    let mut all = vec![
        "-m",
        "deformgen_policy.replay",
        source_dataset().to_str().unwrap(),
    ];
    all.extend_from_slice(args);
    Background::python(&all, "replaying")
}

fn fault_server(service: &str, mode: &str, after: &str) -> Background {
    let script = Path::new(WORKSPACE).join("tests/python/fault_policy.py");
    Background::python(&[script.to_str().unwrap(), service, mode, after], "ready")
}

/// Runs `eval` on the source state into a fresh folder at the tests' image size; gives the output and the folder.
fn eval(policy: &str, extra: &[&str]) -> (Output, tempfile::TempDir) {
    eval_sized(policy, Some(SIZE), extra)
}

/// The same at image size `size` (the cameras' own when `None`).
fn eval_sized(policy: &str, size: Option<&str>, extra: &[&str]) -> (Output, tempfile::TempDir) {
    let out = tempfile::tempdir().unwrap();
    let mut args = Vec::new();
    if let Some(size) = size {
        args.extend_from_slice(&["--size", size]);
    }
    args.extend_from_slice(extra);
    (crate::common::eval_source(policy, out.path(), &args), out)
}

/// Asserts that an evaluation at image size `size` with `extra` is
/// refused, saying `says`, and writes nothing into its folder.
fn refused_writing_nothing(size: Option<&str>, extra: &[&str], says: &str) {
    let (refused, out) = eval_sized("iox2:nobody", size, extra);
    assert!(!refused.status.success());
    assert!(text(&refused).contains(says), "{}", text(&refused));
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);
}

/// The episode lines and the summary of an evaluation folder.
fn results(dir: &Path) -> (Vec<serde_json::Value>, serde_json::Value) {
    let lines = std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap();
    let episodes = lines
        .lines()
        .map(|l| serde_json::from_str(l).expect("every line is JSON"))
        .collect();
    let summary = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
        .expect("the summary is JSON");
    (episodes, summary)
}

fn assert_source_success(out: &Output, dir: &Path) {
    assert!(out.status.success(), "{}", text(out));
    let (episodes, summary) = results(dir);
    assert_eq!(episodes.len(), 2);
    for e in &episodes {
        assert_eq!(e["success"], true, "{e}");
        assert!(e["reason"].is_null(), "{e}");
    }
    assert_eq!(summary["successes"], 2, "{summary}");
    assert_eq!(summary["success_rate"], 1.0);
    let low = summary["wilson_95"][0].as_f64().unwrap();
    assert!(
        (low - 0.342).abs() < 0.01,
        "Wilson interval of 2/2: {summary}"
    );
}

#[test]
fn the_replay_policy_over_iceoryx2_reproduces_the_demos_success() {
    let service = format!("deformgen/{}/policy", unique("iox2"));
    let _server = replay_server(&["--service", &service]);
    let (out, dir) = eval(
        &format!("iox2:{service}"),
        &["--episodes", "2", "--workers", "2"],
    );
    assert_source_success(&out, dir.path());
}

#[test]
fn the_replay_policy_over_the_openpi_websocket_reproduces_the_demos_success() {
    let server = replay_server(&["--ws-port", "0"]);
    let (out, dir) = eval(
        &server.ws_address(),
        &["--episodes", "2", "--workers", "2", "--mcap"],
    );
    assert_source_success(&out, dir.path());
    for e in 0..2 {
        let mcap = dir.path().join(format!("rollouts/episode_{e:06}.mcap"));
        assert!(
            std::fs::metadata(&mcap).unwrap().len() > 1000,
            "{}",
            mcap.display()
        );
    }
}

#[test]
fn a_missing_server_is_named_and_nothing_is_written() {
    let service = format!("deformgen/{}/policy", unique("missing"));
    let (out, dir) = eval(&format!("iox2:{service}"), &["--episodes", "1"]);
    assert!(!out.status.success());
    let message = text(&out);
    assert!(
        message.contains(&service) && message.contains("start the server"),
        "{message}"
    );
    assert!(!dir.path().join("episodes.jsonl").exists());
    let (out, _) = eval("ws://127.0.0.1:9", &["--episodes", "1"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("ws://127.0.0.1:9"), "{}", text(&out));
    let (out, _) = eval("tcp://x", &["--episodes", "1"]);
    assert!(
        text(&out).contains("neither iox2:SERVICE nor ws://HOST:PORT"),
        "{}",
        text(&out)
    );
}

/// Two short episodes against a server in fault `mode` after two good
/// answers, over iceoryx2 (or the OpenPI websocket, when `websocket`).
fn faulty_run(
    mode: &str,
    websocket: bool,
    extra: &[&str],
) -> (Output, Vec<serde_json::Value>, serde_json::Value) {
    let address = match websocket {
        true => "ws:0".to_string(),
        false => format!("deformgen/{}/policy", unique(mode)),
    };
    let server = fault_server(&address, mode, "2");
    let policy = match websocket {
        true => server.ws_address(),
        false => format!("iox2:{address}"),
    };
    let mut args = vec![
        "--episodes",
        "2",
        "--workers",
        "1",
        "--max-frames",
        "40",
        "--timeout-ms",
        "800",
    ];
    args.extend_from_slice(extra);
    let (out, dir) = eval(&policy, &args);
    let (episodes, summary) = results(dir.path());
    (out, episodes, summary)
}

#[test]
fn a_server_that_dies_fails_its_episode_and_the_run_goes_on() {
    let (out, episodes, summary) = faulty_run("die", false, &[]);
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(episodes.len(), 2, "both episodes are recorded");
    let reason = episodes[0]["reason"].as_str().unwrap();
    // Whichever process cleans the dead node first, the episode says the server went away.
    assert!(reason.contains("the policy server went away"), "{reason}");
    assert_eq!(episodes[0]["frames"], 10, "two chunks of five ran");
    assert_eq!(episodes[0]["policy_fault"], true);
    assert!(
        episodes[1]["reason"]
            .as_str()
            .unwrap()
            .contains("no policy server")
    );
    assert_eq!(summary["episodes"], 2);
    assert_eq!(summary["policy_failures"], 2);
    assert!(summary["stopped"].is_null());
}

#[test]
fn fail_fast_stops_the_run_at_the_first_policy_failure() {
    let (out, episodes, summary) = faulty_run("die", false, &["--fail-fast"]);
    assert!(!out.status.success());
    assert!(text(&out).contains("--fail-fast"), "{}", text(&out));
    assert_eq!(episodes.len(), 1);
    assert_eq!(summary["episodes"], 1);
    assert_eq!(summary["episodes_requested"], 2);
    assert!(summary["stopped"].as_str().unwrap().contains("episode 0"));
}

#[test]
fn a_hanging_server_times_out() {
    let (out, episodes, _) = faulty_run("hang", false, &[]);
    assert!(out.status.success(), "{}", text(&out));
    for e in &episodes {
        let reason = e["reason"].as_str().unwrap();
        assert!(reason.contains("did not answer within 800 ms"), "{reason}");
    }
}

#[test]
fn bad_actions_fail_the_episode_before_the_robot_gets_them() {
    for (mode, says) in [
        ("nan", "is NaN"),
        ("length", "7 components"),
        ("quaternion", "has norm 2"),
        ("raise", "RuntimeError: the model is not loaded"),
    ] {
        let (out, episodes, summary) = faulty_run(mode, false, &[]);
        assert!(out.status.success(), "{mode}: {}", text(&out));
        let e = &episodes[0];
        assert!(e["reason"].as_str().unwrap().contains(says), "{mode}: {e}");
        assert_eq!(
            e["frames"], 10,
            "{mode}: no action of the bad chunk ran: {e}"
        );
        assert_eq!(e["success"], false);
        assert_eq!(summary["policy_failures"], 2, "{mode}");
    }
}

#[test]
fn a_python_payload_of_the_wrong_layout_is_refused_with_the_fix() {
    let service = format!("deformgen/{}/policy", unique("layout"));
    let _server = fault_server(&service, "wrong-layout", "0");
    let (out, dir) = eval(&format!("iox2:{service}"), &["--episodes", "1"]);
    assert!(!out.status.success());
    let message = text(&out);
    assert!(message.contains("another layout"), "{message}");
    assert!(
        message.contains("pip install plugins/policy-python"),
        "{message}"
    );
    assert!(!dir.path().join("episodes.jsonl").exists());
}

#[test]
fn the_python_mirrors_match_the_rust_layouts() {
    let out = deformgen(&["schemas"]);
    assert!(out.status.success());
    let rust: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let python = Command::new(crate::common::python())
        .args([
            "-c",
            "import json, deformgen_policy; print(json.dumps(deformgen_policy.layouts()))",
        ])
        .output()
        .unwrap();
    assert!(python.status.success(), "{}", text(&python));
    let python: serde_json::Value = serde_json::from_slice(&python.stdout).unwrap();
    assert_eq!(
        rust, python,
        "size, alignment and every field's offset and size"
    );
    assert_eq!(rust.as_array().unwrap().len(), 5);
}

#[cfg(feature = "bench")]
#[test]
fn the_ipc_benchmark_reports_every_peer_and_the_closed_loop() {
    let out = deformgen(&[
        "bench",
        "ipc",
        "--count",
        "40",
        "--warmup",
        "4",
        "--size",
        SIZE,
        "--eval-frames",
        "20",
        "--workers",
        "1",
        "--python",
        &crate::common::python(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", text(&out));
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let trips: Vec<(&str, &str)> = rows
        .iter()
        .filter(|r| match (r["p50_us"].as_f64(), r["p99_us"].as_f64()) {
            (Some(p50), Some(p99)) => p50 > 0.0 && p99 >= p50,
            _ => false,
        })
        .map(|r| {
            (
                r["peer"].as_str().unwrap(),
                r["transport"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        trips,
        [
            ("rust", "iceoryx2"),
            ("rust", "websocket"),
            ("python", "iceoryx2"),
            ("python", "websocket")
        ]
    );
    let loops: Vec<&serde_json::Value> =
        rows.iter().filter(|r| r["closed_loop"] == "rope").collect();
    assert_eq!(loops.len(), 2);
    assert!(loops.iter().all(|r| r["frames"] == 20), "{loops:?}");
}

#[test]
fn the_openpi_bridge_carries_the_replay_from_shared_memory_to_a_websocket_server() {
    let ws = replay_server(&["--ws-port", "0"]);
    let service = format!("deformgen/{}/policy", unique("bridge"));
    let url = ws.ws_address();
    let _bridge = Background::python(
        &[
            "-m",
            "deformgen_policy.openpi_bridge",
            "--service",
            &service,
            "--server",
            &url,
        ],
        "bridging",
    );
    let (out, dir) = eval(
        &format!("iox2:{service}"),
        &["--episodes", "2", "--workers", "2"],
    );
    assert_source_success(&out, dir.path());
}

/// The episode lines of a folder without their times, in episode order.
fn verdicts(dir: &Path) -> Vec<serde_json::Value> {
    let (mut episodes, _) = results(dir);
    for e in &mut episodes {
        let map = e.as_object_mut().unwrap();
        map.remove("wall_s");
        map.remove("policy_s");
    }
    episodes.sort_by_key(|e| e["episode"].as_u64());
    episodes
}

#[test]
fn one_and_two_workers_give_the_same_episodes() {
    let service = format!("deformgen/{}/policy", unique("workers"));
    let _server = replay_server(&["--service", &service, "--horizon", "7"]);
    let policy = format!("iox2:{service}");
    let args = ["--episodes", "2", "--max-frames", "90", "--replan", "5"];
    let (one, one_dir) = eval(&policy, &[&args[..], &["--workers", "1"]].concat());
    let (two, two_dir) = eval(&policy, &[&args[..], &["--workers", "2"]].concat());
    assert!(
        one.status.success() && two.status.success(),
        "{}{}",
        text(&one),
        text(&two)
    );
    let (a, b) = (verdicts(one_dir.path()), verdicts(two_dir.path()));
    assert_eq!(a.len(), 2);
    assert_eq!(a, b, "the outcome of every episode, to the last digit");
    assert_eq!(a[0]["frames"], 90);
}

#[test]
fn bad_evaluation_settings_are_refused_and_nothing_is_lost() {
    let service = format!("deformgen/{}/policy", unique("settings"));
    let _server = fault_server(&service, "hang", "1000");
    let policy = format!("iox2:{service}");
    let (out, dir) = eval(&policy, &["--episodes", "1", "--max-frames", "5"]);
    assert!(out.status.success(), "{}", text(&out));
    let before = std::fs::read(dir.path().join("episodes.jsonl")).unwrap();
    let again = deformgen(&[
        "eval",
        "--task",
        "rope",
        "--states",
        "source",
        "--policy",
        &policy,
        "--episodes",
        "1",
        "--size",
        SIZE,
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(!again.status.success());
    assert!(
        text(&again).contains("already holds an evaluation"),
        "{}",
        text(&again)
    );
    assert_eq!(
        std::fs::read(dir.path().join("episodes.jsonl")).unwrap(),
        before
    );
    let (zero, _) = eval(&policy, &["--episodes", "1", "--replan", "0"]);
    assert!(
        text(&zero).contains("--replan at least 1"),
        "{}",
        text(&zero)
    );
    let states = deformgen(&[
        "eval",
        "--task",
        "rope",
        "--states",
        "/no/such/folder",
        "--policy",
        &policy,
        "--episodes",
        "1",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    assert!(
        text(&states).contains("--states /no/such/folder"),
        "{}",
        text(&states)
    );
}

#[test]
fn states_come_from_a_perturbation_folder() {
    let probe = crate::common::probe_build("probe", &[]);
    let folder = tempfile::tempdir().unwrap();
    let states = folder.path().join("states");
    let perturbed = Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args([
            "perturb",
            "--task",
            "rope",
            "--count",
            "2",
            "--workers",
            "1",
            "--strategy",
        ])
        .arg(&probe)
        .arg("--out")
        .arg(&states)
        .output()
        .unwrap();
    assert!(perturbed.status.success(), "{}", text(&perturbed));
    let service = format!("deformgen/{}/policy", unique("folder"));
    let _server = fault_server(&service, "hang", "1000");
    let out = tempfile::tempdir().unwrap();
    let run = deformgen(&[
        "eval",
        "--task",
        "rope",
        "--states",
        folder.path().to_str().unwrap(),
        "--policy",
        &format!("iox2:{service}"),
        "--episodes",
        "3",
        "--workers",
        "1",
        "--max-frames",
        "5",
        "--size",
        SIZE,
        "--out",
        out.path().to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", text(&run));
    let (episodes, _) = results(out.path());
    let starts: Vec<u64> = episodes
        .iter()
        .map(|e| e["state"].as_u64().unwrap())
        .collect();
    assert_eq!(starts, [0, 1, 0], "episode e starts from state e modulo 2");
}

#[test]
fn websocket_faults_fail_the_episode_and_the_run_goes_on() {
    for (mode, says) in [
        ("raise", "RuntimeError: the model is not loaded"),
        ("hang", "did not answer within 800 ms"),
        ("nan", "is NaN"),
        ("die", "the policy server went away"),
    ] {
        let (out, episodes, summary) = faulty_run(mode, true, &[]);
        assert!(out.status.success(), "{mode}: {}", text(&out));
        let reason = episodes[0]["reason"].as_str().unwrap();
        assert!(reason.contains(says), "{mode}: {reason}");
        assert_eq!(episodes[0]["frames"], 10, "{mode}");
        assert_eq!(summary["episodes"], 2, "{mode}");
    }
}

#[test]
fn eval_follows_the_released_protocol_by_default() {
    let service = format!("deformgen/{}/policy", unique("protocol"));
    let _server = Background::python(
        &["-m", "deformgen_policy.echo", "--service", &service],
        "echoing on",
    );
    let policy = format!("iox2:{service}");
    // No --episodes and no --max-frames: one rollout per state, 900 policy frames after the 30 settling ones.
    let (out, dir) = eval(&policy, &[]);
    assert!(out.status.success(), "{}", text(&out));
    let (episodes, summary) = results(dir.path());
    assert_eq!(episodes.len(), 1, "one rollout for the one source state");
    assert_eq!(episodes[0]["frames"], 900, "{}", episodes[0]);
    assert_eq!(summary["max_frames"], 900);
    assert_eq!(summary["protocol"], "released");
    // The released evaluation rule decides; every rope rule is recorded.
    let outcome = &episodes[0]["outcome"];
    assert_eq!(outcome["rule"], "released-eval", "{outcome}");
    let rules = outcome["success_by_rule"].as_object().unwrap();
    assert_eq!(rules.len(), 4, "{outcome}");
    let by_rule = summary["success_by_rule"].as_object().unwrap();
    assert_eq!(by_rule.len(), 4, "{summary}");
    // The arm held still: the rope never reached the clip under any rule.
    assert!(by_rule.values().all(|rate| rate == 0.0), "{summary}");
    let (bad, other) = eval(&policy, &["--protocol", "fancy"]);
    assert!(!bad.status.success());
    assert!(
        text(&bad).contains("fancy") && text(&bad).contains("released, default"),
        "{}",
        text(&bad)
    );
    assert_eq!(
        std::fs::read_dir(other.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

/// Every observation carries the object keypoints, over iceoryx2 with
/// images and over the websocket without: what the Python server received
/// is the rollout's recorded particles at the task's keypoint indices
/// (those the source dataset's info.json names), frame by frame.
#[test]
fn observations_carry_the_object_keypoints_with_images_or_without() {
    let info = source_dataset().join("meta/info.json");
    let count = source_keypoint_count();
    let script = Path::new(WORKSPACE).join("tests/python/keypoint_policy.py");
    for (websocket, cameras) in [(false, "both"), (true, "none")] {
        let logs = tempfile::tempdir().unwrap();
        let log = logs.path().join("observed.jsonl");
        let service = match websocket {
            true => "ws:0".to_string(),
            false => format!("deformgen/{}/policy", unique("keypoints")),
        };
        let images = if cameras == "both" { "images" } else { "none" };
        let server = Background::python(
            &[
                script.to_str().unwrap(),
                &service,
                log.to_str().unwrap(),
                &count,
                images,
            ],
            "ready",
        );
        let policy = match websocket {
            true => server.ws_address(),
            false => format!("iox2:{service}"),
        };
        let size = (cameras == "both").then_some(SIZE);
        let extra = [
            "--cameras",
            cameras,
            "--max-frames",
            "40",
            "--replan",
            "5",
            "--mcap",
            "--fail-fast",
        ];
        let (run, out) = eval_sized(&policy, size, &extra);
        assert!(run.status.success(), "{cameras}: {}", text(&run));
        let (episodes, summary) = results(out.path());
        assert!(episodes[0]["reason"].is_null(), "{}", episodes[0]);
        let shown = if cameras == "both" {
            serde_json::json!("rendered")
        } else {
            serde_json::Value::Null
        };
        assert_eq!(
            summary["images"], shown,
            "{cameras}: the summary names the images shown"
        );
        // And how they were drawn: the rope's splats, its default.
        let drawn = match cameras {
            "both" => serde_json::json!("splat"),
            _ => serde_json::Value::Null,
        };
        assert_eq!(summary["renderer"], drawn, "{cameras}");
        let mcap = out.path().join("rollouts/episode_000000.mcap");
        let checked = crate::common::run_python(
            "check_datasets.py",
            &[
                "observed",
                log.to_str().unwrap(),
                mcap.to_str().unwrap(),
                info.to_str().unwrap(),
            ],
        );
        assert!(checked.contains("observed ok: 8 observations"), "{checked}");
    }
    // Images without cameras is a contradiction, refused before anything is written.
    refused_writing_nothing(Some(SIZE), &["--cameras", "none"], "--cameras none");
}

/// The front images a `keypoint_policy.py` server was shown under `--images
/// IMAGES`, frame by frame, and the run's summary.
fn front_images_shown(images: &str) -> (Vec<(u64, Vec<u8>)>, serde_json::Value) {
    let logs = tempfile::tempdir().unwrap();
    let log = logs.path().join("observed.jsonl");
    let service = format!("deformgen/{}/policy", unique("images"));
    let script = Path::new(WORKSPACE).join("tests/python/keypoint_policy.py");
    let count = source_keypoint_count();
    let _server = Background::python(
        &[
            script.to_str().unwrap(),
            &service,
            log.to_str().unwrap(),
            &count,
            "images",
        ],
        "ready",
    );
    let extra = ["--images", images, "--max-frames", "10", "--replan", "5"];
    let (run, out) = eval(&format!("iox2:{service}"), &extra);
    assert!(run.status.success(), "{images}: {}", text(&run));
    let shown = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .map(|v| {
            let bytes = v["front"].as_array().unwrap();
            let front = bytes.iter().map(|b| b.as_u64().unwrap() as u8).collect();
            (v["frame"].as_u64().unwrap(), front)
        })
        .collect();
    (shown, results(out.path()).1)
}

fn source_keypoint_count() -> String {
    let info = source_dataset().join("meta/info.json");
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&info).unwrap()).unwrap();
    info["keypoint_indices"]
        .as_array()
        .unwrap()
        .len()
        .to_string()
}

#[test]
fn video_images_are_the_rendered_frames_through_the_datasets_codec() {
    let (rendered, summary) = front_images_shown("rendered");
    assert_eq!(summary["images"], "rendered");
    let (video, summary) = front_images_shown("video");
    assert_eq!(summary["images"], "video");
    let frames = |shown: &[(u64, Vec<u8>)]| shown.iter().map(|(f, _)| *f).collect::<Vec<_>>();
    assert_eq!(frames(&rendered), vec![0, 5]);
    assert_eq!(frames(&video), vec![0, 5]);
    // The first frame of a stream depends on that frame alone: the
    // policy's is the rendered one encoded and decoded as `train` reads it.
    let (width, height) = SIZE.split_once('x').unwrap();
    let size = (width.parse().unwrap(), height.parse().unwrap());
    let mut expected = rendered[0].1.clone();
    VideoRoundTrip::new(size, 30)
        .unwrap()
        .pass(&mut expected)
        .unwrap();
    assert!(video[0].1 == expected, "frame 0 is not the round trip's");
    assert!(video[0].1 != rendered[0].1, "the codec changed nothing");
    // Video images without cameras is a contradiction, refused before anything is written.
    refused_writing_nothing(
        None,
        &["--cameras", "none", "--images", "video"],
        "--images video",
    );
}
