//! LeRobot's own tools on our files, as a LeRobot user meets them: its
//! dataset reader, `lerobot-train` (a small ACT for a few steps) on a
//! camera-less and on a camera dataset, and
//! `deformgen_policy.lerobot_policy` serving each checkpoint to `eval`
//! over iceoryx2. They need the LeRobot lane's Python
//! (`DEFORMGEN_LEROBOT_PYTHON`, which `.ci/run` makes).

use std::path::{Path, PathBuf};
use std::process::Command;

use crate::common::{
    Background, all_plugins, deformgen, eval_source, lerobot_python, output_text as text,
    run_python_in, unique,
};

/// The camera dataset's image size: small, so that ResNet-18 trains fast.
const SIZE: &str = "96x64";

/// Generates two rope episodes (states 5 and 6 of seed 1600, which succeed)
/// into `out` with `extra` arguments; gives the training split's LeRobot
/// v3.0 dataset.
fn dataset(out: &Path, extra: &[&str]) -> PathBuf {
    let mut args = vec![
        "generate",
        "--task",
        "rope",
        "--states",
        "2",
        "--train",
        "2",
        "--test",
        "0",
        "--seed",
        "1605",
        "--workers",
        "2",
        "--quiet",
        "--out",
    ];
    args.push(out.to_str().unwrap());
    args.extend_from_slice(extra);
    args.extend(["--plugins", all_plugins().to_str().unwrap()]);
    let run = deformgen(&args);
    assert!(run.status.success(), "{}", text(&run));
    assert!(
        text(&run).contains("2 of 2 episodes succeeded"),
        "{}",
        text(&run)
    );
    out.join("train/lerobot-v3")
}

/// Trains a small ACT with `lerobot-train` on `dataset` for 3 steps into
/// `out`, as docs/lerobot.md's recipe does (no hub, PyAV decoding, no
/// downloaded backbone); gives its `pretrained_model` folder.
fn lerobot_train(dataset: &Path, out: &Path) -> PathBuf {
    let flag = |name: &str, value: &str| format!("--{name}={value}");
    let args = [
        "-m".into(),
        "lerobot.scripts.lerobot_train".into(),
        flag("dataset.repo_id", "deformgen/rope"),
        flag("dataset.root", dataset.to_str().unwrap()),
        flag("dataset.video_backend", "pyav"),
        flag("policy.type", "act"),
        flag("policy.device", "cpu"),
        flag("policy.push_to_hub", "false"),
        flag("policy.pretrained_backbone_weights", "null"),
        flag("policy.dim_model", "32"),
        flag("policy.n_heads", "2"),
        flag("policy.dim_feedforward", "64"),
        flag("policy.n_encoder_layers", "1"),
        flag("policy.n_decoder_layers", "1"),
        flag("policy.n_vae_encoder_layers", "1"),
        flag("policy.latent_dim", "8"),
        flag("policy.chunk_size", "10"),
        flag("policy.n_action_steps", "10"),
        flag("steps", "3"),
        flag("batch_size", "4"),
        flag("num_workers", "0"),
        flag("save_freq", "3"),
        flag("log_freq", "1"),
        flag("wandb.enable", "false"),
        flag("output_dir", out.to_str().unwrap()),
    ];
    let run = Command::new(lerobot_python())
        .args(&args)
        .env("HF_HUB_OFFLINE", "1")
        .output()
        .expect("run lerobot-train");
    assert!(
        run.status.success(),
        "lerobot-train failed:\n{}",
        text(&run)
    );
    let checkpoint = out.join("checkpoints/last/pretrained_model");
    assert!(
        checkpoint.join("config.json").is_file(),
        "no checkpoint in {}:\n{}",
        out.display(),
        text(&run)
    );
    checkpoint
}

/// Serves `checkpoint` through the wrapper on a fresh service; gives the
/// server and the `eval --policy` value.
fn serve(checkpoint: &Path, label: &str) -> (Background, String) {
    let service = format!("deformgen/{}/policy", unique(label));
    let server = Background::lerobot(
        &[
            "-m",
            "deformgen_policy.lerobot_policy",
            checkpoint.to_str().unwrap(),
            "--service",
            &service,
        ],
        "serving",
    );
    (server, format!("iox2:{service}"))
}

/// Evaluates `policy` for one short episode from the source state with
/// `extra` arguments; gives its one episode line.
fn one_episode(policy: &str, extra: &[&str]) -> serde_json::Value {
    let out = tempfile::tempdir().unwrap();
    let mut args = vec![
        "--episodes",
        "1",
        "--max-frames",
        "30",
        "--workers",
        "1",
        "--timeout-ms",
        "60000",
    ];
    args.extend_from_slice(extra);
    let run = eval_source(policy, out.path(), &args);
    assert!(run.status.success(), "{}", text(&run));
    let lines = std::fs::read_to_string(out.path().join("episodes.jsonl")).unwrap();
    let episodes: Vec<serde_json::Value> = lines
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(episodes.len(), 1, "{lines}");
    episodes[0].clone()
}

/// Asserts that `episode` ran to its end with no policy fault.
fn served_whole(episode: &serde_json::Value) {
    assert_eq!(episode["policy_fault"], false, "{episode}");
    assert_eq!(episode["frames"], 30, "{episode}");
    assert!(episode["requests"].as_u64().unwrap() >= 1, "{episode}");
}

/// Generates a dataset into `dir` with `extra` arguments, checks that
/// LeRobot's reader says `reader_says` of it, and trains an ACT on it;
/// gives the checkpoint.
fn read_and_trained(dir: &Path, extra: &[&str], reader_says: &str) -> PathBuf {
    let dataset = dataset(&dir.join("run"), extra);
    let printed = run_python_in(
        &lerobot_python(),
        "check_lerobot.py",
        &[dataset.to_str().unwrap()],
    );
    assert!(
        printed.contains("LeRobotDataset ok: 2 episodes") && printed.contains(reader_says),
        "{printed}"
    );
    lerobot_train(&dataset, &dir.join("act"))
}

#[test]
fn a_camera_less_dataset_is_read_trained_on_and_its_act_checkpoint_served() {
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = read_and_trained(dir.path(), &["--cameras", "none"], "0 cameras");
    let (_server, policy) = serve(&checkpoint, "lerobot-blind");
    served_whole(&one_episode(&policy, &["--cameras", "none"]));
}

#[test]
fn a_camera_dataset_is_read_trained_on_and_its_checkpoint_refuses_a_blind_eval() {
    let dir = tempfile::tempdir().unwrap();
    let checkpoint = read_and_trained(dir.path(), &["--size", SIZE], "2 cameras 3x64x96");
    let (_server, policy) = serve(&checkpoint, "lerobot-cameras");
    served_whole(&one_episode(&policy, &["--size", SIZE]));

    let blind = one_episode(&policy, &["--cameras", "none"]);
    assert_eq!(blind["policy_fault"], true, "{blind}");
    assert_eq!(
        blind["requests"], 1,
        "refused on the first observation: {blind}"
    );
    let reason = blind["reason"].as_str().unwrap();
    assert!(
        reason.contains("observation.images.front") && reason.contains("--cameras both"),
        "{reason}"
    );
}
