//! `deformgen train` as a user runs it, on the source demonstration's
//! dataset (state, action, keypoints and both cameras at 64 x 36): the
//! loss falls, the
//! same seed gives the same weights on any thread count, a run stopped at
//! a checkpoint resumes to the uninterrupted run's weights, and bad input
//! is refused with what was wrong and nothing lost.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use crate::common::{deformgen, generate_source, output_text as text};
use deformgen::train::policy::TrainedPolicy;

/// The source demonstration as a LeRobot v3.0 dataset with both cameras
/// at 64 x 36, made once.
fn dataset() -> &'static Path {
    static DATASET: OnceLock<PathBuf> = OnceLock::new();
    DATASET.get_or_init(|| {
        let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("train-source");
        let _ = std::fs::remove_dir_all(&out);
        let run = generate_source(&out, &["--size", "64x36"]);
        assert!(run.status.success(), "{}", text(&run));
        out.join("train/lerobot-v3")
    })
}

/// A copy of the dataset in `to` without the features `removed`.
fn without_features(to: &Path, removed: &[&str]) -> PathBuf {
    copy_tree(dataset(), to);
    let info_path = to.join("meta/info.json");
    let mut info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&info_path).unwrap()).unwrap();
    let features = info["features"].as_object_mut().unwrap();
    for key in removed {
        features.remove(*key);
    }
    std::fs::write(&info_path, info.to_string()).unwrap();
    to.to_path_buf()
}

/// Trains with `settings` on `dataset` twice over (two episodes, one
/// held out) into `out`, with `extra` options.
fn train_on(dataset: &Path, settings: &[&str], out: &Path, extra: &[&str]) -> Output {
    let data = dataset.to_str().unwrap();
    let out = out.to_str().unwrap();
    let mut args = vec![
        "train",
        "--dataset",
        data,
        "--dataset",
        data,
        "--quiet",
        "--out",
        out,
    ];
    args.extend_from_slice(settings);
    args.extend_from_slice(extra);
    deformgen(&args)
}

/// The keypoints policy, 200 steps, into `out`.
fn train(out: &Path, extra: &[&str]) -> Output {
    let settings = [
        "--policy",
        "keypoints",
        "--steps",
        "200",
        "--checkpoint-every",
        "50",
    ];
    train_on(dataset(), &settings, out, extra)
}

fn trained(out: &Path, extra: &[&str]) -> serde_json::Value {
    let run = train(out, extra);
    assert!(run.status.success(), "{}", text(&run));
    serde_json::from_str(&std::fs::read_to_string(out.join("train.json")).unwrap()).unwrap()
}

fn weights(out: &Path) -> Vec<u8> {
    std::fs::read(out.join("model.safetensors")).unwrap()
}

#[test]
fn the_loss_falls_and_the_same_seed_gives_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let record = trained(&a, &["--threads", "2"]);
    let loss: Vec<f64> = serde_json::from_value(record["loss"].clone()).unwrap();
    assert_eq!(loss.len(), 200);
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (first, last) = (mean(&loss[..10]), mean(&loss[190..]));
    assert!(last < 0.5 * first, "loss {first} -> {last}");
    let validation = record["validation"].as_array().unwrap();
    assert_eq!(validation.len(), 4, "a validation loss at every checkpoint");
    assert_eq!(record["episodes"], serde_json::json!([1, 1]));
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["policy"], "keypoints");
    assert_eq!(
        config["observation_keys"],
        serde_json::json!(["observation.state", "observation.environment_state"])
    );
    assert_eq!(config["shape"]["environment_dim"], 96);
    assert!(std::fs::metadata(a.join("loss.png")).unwrap().len() > 1000);
    // The held-out episode is the dataset's one episode, so the open-loop
    // error on the dataset is the last validation loss, to the bit.
    let scored = deformgen(&[
        "policy",
        "loss",
        "--checkpoint",
        a.to_str().unwrap(),
        "--dataset",
        dataset().to_str().unwrap(),
        "--json",
    ]);
    assert!(scored.status.success(), "{}", text(&scored));
    let score: serde_json::Value = serde_json::from_slice(&scored.stdout).unwrap();
    assert_eq!(score["normalised"], validation[3]["loss"], "{score}");
    assert_eq!(score["episodes"], 1);
    let position_m = score["by_component"][0].as_f64().unwrap();
    assert!(position_m > 0.0 && position_m < 0.05, "{score}");
    trained(&b, &["--threads", "1"]);
    assert_eq!(weights(&a), weights(&b), "same seed, same weights");
    let c = dir.path().join("c");
    trained(&c, &["--threads", "2", "--seed", "1"]);
    assert_ne!(weights(&a), weights(&c), "another seed, other weights");
}

#[test]
fn episodes_and_skip_episodes_choose_which_to_train_on_and_too_many_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let record = trained(&one, &["--threads", "1", "--episodes", "1"]);
    assert_eq!(
        record["episodes"],
        serde_json::json!([1, 0]),
        "one episode, none held out"
    );
    assert_eq!(record["settings"]["episodes"], 1);
    let run = train(&dir.path().join("three"), &["--episodes", "3"]);
    assert!(!run.status.success());
    assert!(
        text(&run).contains("--episodes 3: give 1 to the 2 episodes"),
        "{}",
        text(&run)
    );
    assert!(
        !dir.path().join("three").exists(),
        "a refused run wrote its folder"
    );
    let second = dir.path().join("second");
    let record = trained(&second, &["--threads", "1", "--skip-episodes", "1"]);
    assert_eq!(record["episodes"], serde_json::json!([1, 0]), "one skipped");
    assert_eq!(record["settings"]["skip_episodes"], 1);
    assert_eq!(
        weights(&one),
        weights(&second),
        "the two episodes are the same, so either alone gives the same weights"
    );
    for (extra, says) in [
        (
            ["--skip-episodes", "2", "--episodes", "1"],
            "--skip-episodes 2: leave at least one of the 2 episodes",
        ),
        (
            ["--skip-episodes", "1", "--episodes", "2"],
            "--episodes 2: give 1 to the 1 episodes the datasets hold (after any skipped)",
        ),
    ] {
        let refused = dir.path().join("refused");
        let run = train(&refused, &extra);
        assert!(!run.status.success(), "{extra:?}");
        assert!(text(&run).contains(says), "{extra:?}: {}", text(&run));
        assert!(!refused.exists(), "a refused run wrote its folder");
    }
}

#[test]
fn policy_loss_refuses_what_it_cannot_measure() {
    let dir = tempfile::tempdir().unwrap();
    let loss = |checkpoint: &Path, data: &Path| {
        deformgen(&[
            "policy",
            "loss",
            "--checkpoint",
            checkpoint.to_str().unwrap(),
            "--dataset",
            data.to_str().unwrap(),
        ])
    };
    let empty = dir.path().join("not-a-checkpoint");
    std::fs::create_dir_all(&empty).unwrap();
    let run = loss(&empty, dataset());
    assert!(!run.status.success());
    assert!(
        text(&run).contains("cannot load the checkpoint")
            && text(&run).contains("not-a-checkpoint/config.json"),
        "{}",
        text(&run)
    );
    let checkpoint = dir.path().join("checkpoint");
    trained(&checkpoint, &["--threads", "1", "--episodes", "1"]);
    let blind = without_features(
        &dir.path().join("blind"),
        &["observation.environment_state"],
    );
    let run = loss(&checkpoint, &blind);
    assert!(!run.status.success());
    assert!(
        text(&run).contains("observation.environment_state"),
        "{}",
        text(&run)
    );
}

#[test]
fn a_run_stopped_at_a_checkpoint_resumes_to_the_same_weights() {
    let dir = tempfile::tempdir().unwrap();
    let (whole, parts) = (dir.path().join("whole"), dir.path().join("parts"));
    trained(&whole, &["--threads", "2"]);
    let stopped = trained(&parts, &["--threads", "2", "--stop-after", "100"]);
    assert_eq!(stopped["steps_done"], 100);
    let resumed = trained(&parts, &["--threads", "2"]);
    assert_eq!(resumed["steps_done"], 200);
    assert_eq!(weights(&whole), weights(&parts));
    let first: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("train.json")).unwrap()).unwrap();
    assert_eq!(
        first["loss"], resumed["loss"],
        "the same loss at every step"
    );
    // A finished run asked again does nothing and keeps its weights.
    let before = weights(&parts);
    trained(&parts, &["--threads", "2"]);
    assert_eq!(weights(&parts), before);
}

#[test]
fn bad_input_is_refused_and_nothing_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    trained(&out, &["--threads", "2", "--stop-after", "50"]);
    let before = weights(&out);
    // Other settings in the same folder.
    let run = train(&out, &["--threads", "2", "--seed", "9"]);
    assert!(!run.status.success());
    assert!(
        text(&run).contains("holds a training run with other settings"),
        "{}",
        text(&run)
    );
    assert_eq!(weights(&out), before);
    // A dataset without the keypoints the policy reads.
    let old = without_features(&dir.path().join("old"), &["observation.environment_state"]);
    let fresh = dir.path().join("fresh");
    let run = deformgen(&[
        "train",
        "--dataset",
        old.to_str().unwrap(),
        "--policy",
        "keypoints",
        "--steps",
        "5",
        "--out",
        fresh.to_str().unwrap(),
    ]);
    assert!(!run.status.success());
    assert!(
        text(&run).contains(
            "has no feature `observation.environment_state`, which the keypoints policy reads"
        ),
        "{}",
        text(&run)
    );
    assert!(!fresh.exists(), "nothing written");
    // Not a dataset at all, and zero steps.
    for (args, says) in [
        (
            vec!["--dataset", dir.path().to_str().unwrap(), "--steps", "5"],
            "is not a LeRobot v3.0 dataset",
        ),
        (
            vec!["--dataset", dataset().to_str().unwrap(), "--steps", "0"],
            "must be at least 1",
        ),
    ] {
        let mut all = vec![
            "train",
            "--policy",
            "keypoints",
            "--out",
            fresh.to_str().unwrap(),
        ];
        all.extend(args);
        let run = deformgen(&all);
        assert!(!run.status.success());
        assert!(text(&run).contains(says), "{}", text(&run));
        assert!(!fresh.exists(), "nothing written");
    }
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap().flatten() {
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// The (state, keypoints, action) of every frame of an evaluation's recording.
fn recorded_frames(mcap: &Path) -> Vec<([f32; 8], Vec<f32>, [f32; 8])> {
    let bytes = std::fs::read(mcap).unwrap();
    let mut by_topic: std::collections::BTreeMap<String, Vec<Vec<f32>>> = Default::default();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        if topic.starts_with("/observation") || topic == "/action" {
            let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
            let values = value["value"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() as f32)
                .collect();
            by_topic.entry(topic).or_default().push(values);
        }
    }
    let eight = |v: &Vec<f32>| -> [f32; 8] { v[..].try_into().unwrap() };
    let states = &by_topic["/observation/state"];
    (0..states.len())
        .map(|f| {
            (
                eight(&states[f]),
                by_topic["/observation/environment_state"][f].clone(),
                eight(&by_topic["/action"][f]),
            )
        })
        .collect()
}

/// `policy serve` of `checkpoint` replanning every `replan` frames (its whole chunk when none), once
/// it says `ready`, and its `eval --policy` address.
fn served(
    checkpoint: &Path,
    replan: Option<&str>,
    ready: &str,
) -> (crate::common::Background, String) {
    let service = format!("deformgen/{}/policy", crate::common::unique("trained"));
    let mut server = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    server.args([
        "policy",
        "serve",
        "--checkpoint",
        checkpoint.to_str().unwrap(),
        "--service",
        &service,
    ]);
    if let Some(replan) = replan {
        server.args(["--replan", replan]);
    }
    (
        crate::common::Background::start(server, ready),
        format!("iox2:{service}"),
    )
}

/// A checkpoint served by `policy serve` through `eval` (shared memory, no
/// cameras, an observation every frame, a new chunk every 5) executes
/// exactly the actions the same policy computes in process from the
/// observations the rollout recorded; two episodes evaluated at once on
/// the one server each get those same actions.
#[test]
fn a_served_checkpoint_acts_as_the_policy_in_process() {
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = dir.path().join("checkpoint");
    trained(&checkpoint, &["--threads", "2"]);
    // Without --replan the server executes the checkpoint's whole chunk.
    drop(served(&checkpoint, None, "chunk 50, replan 50)"));
    let (_server, policy_address) = served(&checkpoint, Some("5"), "serving the keypoints policy");
    let evaluate = |out: &Path, episodes: &str| {
        let extra = [
            "--cameras",
            "none",
            "--max-frames",
            "30",
            "--replan",
            "1",
            "--episodes",
            episodes,
            "--workers",
            episodes,
            "--mcap",
            "--fail-fast",
        ];
        let run = crate::common::eval_source(&policy_address, out, &extra);
        assert!(run.status.success(), "{}", text(&run));
    };
    let out = dir.path().join("eval");
    evaluate(&out, "1");
    let frames = recorded_frames(&out.join("rollouts/episode_000000.mcap"));
    assert_eq!(frames.len(), 30);
    let mut policy = TrainedPolicy::load(&checkpoint, Some(5)).unwrap();
    for (f, (state, environment, action)) in frames.iter().enumerate() {
        let chunk = policy.act(0, f as u64, *state, environment).unwrap();
        assert_eq!(chunk.len(), 50 - f % 5, "frame {f}: the rest of the chunk");
        assert_eq!(chunk[0], *action, "frame {f}");
    }
    assert_ne!(frames[0].2, frames[29].2, "the policy moves the arm");
    let both = dir.path().join("both");
    evaluate(&both, "2");
    for episode in 0..2 {
        let again = recorded_frames(&both.join(format!("rollouts/episode_{episode:06}.mcap")));
        assert_eq!(again, frames, "episode {episode} of two at once");
    }
}

#[test]
fn policy_serve_refuses_what_it_cannot_serve() {
    let dir = tempfile::tempdir().unwrap();
    let serve = |checkpoint: &Path, replan: &str| {
        deformgen(&[
            "policy",
            "serve",
            "--checkpoint",
            checkpoint.to_str().unwrap(),
            "--service",
            "deformgen/nobody/policy",
            "--replan",
            replan,
        ])
    };
    let missing = dir.path().join("missing");
    let run = serve(&missing, "5");
    assert!(!run.status.success());
    assert!(text(&run).contains("missing/config.json"), "{}", text(&run));
    let checkpoint = dir.path().join("checkpoint");
    trained(&checkpoint, &["--threads", "2", "--stop-after", "50"]);
    let run = serve(&checkpoint, "51");
    assert!(
        text(&run).contains("--replan 51: give 1 to the checkpoint's chunk of 50"),
        "{}",
        text(&run)
    );
    let config_path = checkpoint.join("config.json");
    let mut config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&config_path).unwrap()).unwrap();
    for (kind, says) in [
        ("telepathy", "a `telepathy` policy; deformgen runs"),
        (
            "image",
            "a `image` policy without its image size; deformgen runs",
        ),
    ] {
        config["policy"] = kind.into();
        std::fs::write(&config_path, config.to_string()).unwrap();
        let run = serve(&checkpoint, "5");
        assert!(!run.status.success());
        assert!(text(&run).contains(says), "{}", text(&run));
    }
}

/// The image policy at 32 x 16, 80 steps of 16 on `dataset`, into `out`.
fn train_image(out: &Path, dataset: &Path, extra: &[&str]) -> Output {
    let settings = [
        "--policy",
        "image",
        "--image-size",
        "32x16",
        "--steps",
        "80",
        "--batch",
        "16",
        "--checkpoint-every",
        "40",
    ];
    train_on(dataset, &settings, out, extra)
}

/// The image policy learns from the dataset's videos (decoded, shrunk),
/// the same seed gives the same weights on one thread as on two, a
/// served checkpoint drives a rollout that sends both cameras, and a
/// dataset without cameras is refused naming the feature.
#[test]
fn the_image_policy_learns_from_the_videos_and_drives_a_rollout() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let run = train_image(&a, dataset(), &["--threads", "2"]);
    assert!(run.status.success(), "{}", text(&run));
    let record: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("train.json")).unwrap()).unwrap();
    let loss: Vec<f64> = serde_json::from_value(record["loss"].clone()).unwrap();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (first, last) = (mean(&loss[..10]), mean(&loss[70..]));
    assert!(last < 0.5 * first, "loss {first} -> {last}");
    let config: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("config.json")).unwrap()).unwrap();
    assert_eq!(config["policy"], "image");
    assert_eq!(
        config["observation_keys"],
        serde_json::json!([
            "observation.state",
            "observation.images.front",
            "observation.images.wrist"
        ])
    );
    assert_eq!(
        config["image"],
        serde_json::json!({"width": 32, "height": 16})
    );
    let run = train_image(&b, dataset(), &["--threads", "1"]);
    assert!(run.status.success(), "{}", text(&run));
    assert_eq!(weights(&a), weights(&b), "same seed, same weights");
    // Served, it drives a rollout that sends both cameras.
    let (_server, address) = served(&a, Some("10"), "serving the image policy of");
    let out = dir.path().join("eval");
    let extra = ["--size", "64x36", "--max-frames", "20", "--fail-fast"];
    let run = crate::common::eval_source(&address, &out, &extra);
    assert!(run.status.success(), "{}", text(&run));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 1, "{summary}");
    // Without cameras the server refuses, saying what to do.
    let blind = dir.path().join("blind");
    let extra = ["--cameras", "none", "--max-frames", "5", "--fail-fast"];
    let run = crate::common::eval_source(&address, &blind, &extra);
    assert!(
        text(&run).contains("the image policy needs both cameras"),
        "{}",
        text(&run)
    );
    // A dataset without cameras.
    let blind_data = without_features(
        &dir.path().join("blind-data"),
        &["observation.images.front", "observation.images.wrist"],
    );
    let none = dir.path().join("none");
    let run = train_image(&none, &blind_data, &[]);
    assert!(!run.status.success());
    assert!(
        text(&run)
            .contains("has no feature `observation.images.front`, which the image policy reads"),
        "{}",
        text(&run)
    );
    assert!(!none.exists(), "nothing written");
}
