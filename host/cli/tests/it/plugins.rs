//! Plugins as a user meets them: libraries built by cargo, loaded by path,
//! checked for ABI version and kind, failing or panicking in one job only,
//! swapped while `deformgen perturb` runs, and runs killed and resumed.
//!
//! The probe plugin is built here, once per test binary, into
//! `target/plugin-tests`, in variants set by environment variables at build
//! time (see `common`).

use crate::common::{Held, WORKSPACE, library_name, probe_build};
use deformgen::plugin::hot_swap::{HotPlugin, Refresh};
use deformgen::plugin::{CallError, LoadError, PerturbAnswer, Plugin};
use deformgen_ipc_schemas::plugin::abi::{AbiLayout, PluginKind};
use deformgen_ipc_schemas::plugin::author::PerturbInput;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// What the probe says on standard error when it holds a call.
const PROBE_HOLDS: &str = "probe: holding index";

/// The built libraries, by variant.
struct Builds {
    /// The folder of probe version 1.
    folder: PathBuf,
    /// Probe version 2.
    probe_v2: PathBuf,
    /// Probe built for ABI version 99.
    probe_abi: PathBuf,
    probe_layout: PathBuf,
    /// Probe claiming to be a warp plugin.
    probe_warp: PathBuf,
}

fn builds() -> &'static Builds {
    static BUILDS: OnceLock<Builds> = OnceLock::new();
    BUILDS.get_or_init(|| {
        let v1 = probe_build("probe", &[]);
        Builds {
            probe_v2: probe_build("v2", &[("DEFORMGEN_PROBE_VERSION", "2")]),
            probe_abi: probe_build("abi", &[("DEFORMGEN_PROBE_ABI", "99")]),
            probe_layout: probe_build("layout", &[("DEFORMGEN_PROBE_LAYOUT", "wider-request")]),
            probe_warp: probe_build("warp", &[("DEFORMGEN_PROBE_KIND", "warp")]),
            folder: v1.parent().expect("a folder").into(),
        }
    })
}

fn probe_v1() -> PathBuf {
    builds().folder.join(library_name("deformgen-plugin-probe"))
}

/// Replaces `path` by a copy of `with` in one rename, as a build tool would.
fn replace(path: &Path, with: &Path) {
    let staged = path.with_extension("staged");
    std::fs::copy(with, &staged).unwrap();
    std::fs::rename(&staged, path).unwrap();
}

/// Calls a probe plugin on three particles.
fn call(plugin: &Plugin, index: u64, params: &str) -> Result<Vec<[f32; 3]>, CallError> {
    let positions = [[0.0f32, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]];
    let call = PerturbInput {
        positions: &positions,
        rest: &positions,
        params,
        seed: 1,
        index,
        grasp: [0.0; 3],
        table_height: 0.0,
    };
    let mut out = positions.to_vec();
    assert_eq!(plugin.perturb(&call, &mut out)?, PerturbAnswer::Edited);
    Ok(out)
}

#[test]
fn abi_version_and_kind_are_checked_with_both_named() {
    let scratch = tempfile::tempdir().unwrap();
    let err = Plugin::load(&builds().probe_abi, PluginKind::Perturb, scratch.path())
        .err()
        .unwrap();
    assert!(matches!(
        err,
        LoadError::AbiVersion {
            found: 99,
            expected: 3,
            ..
        }
    ));
    let message = err.to_string();
    assert!(
        message.contains("built for plugin ABI version 99, but this host speaks version 3"),
        "{message}"
    );
    // Same version, a request one field wider: refused, both layouts named.
    let err = Plugin::load(&builds().probe_layout, PluginKind::Perturb, scratch.path())
        .err()
        .unwrap();
    let expected = AbiLayout::CURRENT;
    match &err {
        LoadError::AbiLayout {
            found, expected: e, ..
        } => {
            assert_eq!(*e, expected);
            assert_eq!(found.perturb_request, expected.perturb_request + 8);
            assert_eq!(found.vtable, expected.vtable);
        }
        other => panic!("expected a layout refusal, got {other}"),
    }
    let message = err.to_string();
    assert!(
        message.contains(&format!(
            "perturb request {} B",
            expected.perturb_request + 8
        )) && message.contains(&format!("perturb request {} B", expected.perturb_request))
            && message.contains("under the same version"),
        "{message}"
    );
    let err = Plugin::load(&builds().probe_warp, PluginKind::Perturb, scratch.path())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("is a `warp` plugin, but a `perturb` plugin was asked for"),
        "{err}"
    );
    let not_a_library = scratch.path().join("libfake.so");
    std::fs::write(&not_a_library, "not a library").unwrap();
    let err = Plugin::load(&not_a_library, PluginKind::Perturb, scratch.path())
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("cannot load plugin") && err.contains("libfake.so"),
        "{err}"
    );
    let missing = Plugin::load(
        Path::new("/nonexistent.so"),
        PluginKind::Perturb,
        scratch.path(),
    );
    assert!(matches!(missing, Err(LoadError::NotFound { .. })));
    // No copies are left behind in the scratch folder.
    let left: Vec<_> = std::fs::read_dir(scratch.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n.to_string_lossy().contains("probe"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

#[test]
fn a_plan_filled_in_before_an_error_is_freed() {
    let scratch = tempfile::tempdir().unwrap();
    let plugin = Plugin::load(&probe_v1(), PluginKind::Perturb, scratch.path()).unwrap();
    let params = r#"{"strategy": {"plan_then_fail_index": 3, "report_frees_index": 9}}"#;
    let freed = |plugin: &Plugin| match call(plugin, 9, params) {
        Err(CallError::Failed { message, .. }) => message,
        other => panic!("expected the count of freed plans, got {other:?}"),
    };
    assert_eq!(freed(&plugin), "plans freed: 0");
    match call(&plugin, 3, params) {
        Err(CallError::Failed { message, .. }) => {
            assert_eq!(message, "asked to fail after filling in a plan")
        }
        other => panic!("expected the plugin's error, got {other:?}"),
    }
    assert_eq!(freed(&plugin), "plans freed: 1");
}

#[test]
fn errors_and_panics_come_back_as_messages_and_the_plugin_stays_usable() {
    let scratch = tempfile::tempdir().unwrap();
    let plugin = Plugin::load(&probe_v1(), PluginKind::Perturb, scratch.path()).unwrap();
    assert_eq!((plugin.name(), plugin.version()), ("probe", "1"));
    let params = r#"{"strategy": {"fail_index": 1, "panic_index": 2}}"#;
    let failed = call(&plugin, 1, params).unwrap_err();
    assert_eq!(
        failed,
        CallError::Failed {
            plugin: "probe 1".into(),
            message: "asked to fail on index 1".into()
        }
    );
    let panicked = call(&plugin, 2, params).unwrap_err().to_string();
    assert_eq!(
        panicked,
        "plugin probe 1 panicked: asked to panic on index 2"
    );
    let shifted = call(&plugin, 3, params).unwrap();
    assert!((shifted[1][0] - 0.103).abs() < 1e-6, "{shifted:?}");
    let bad = call(&plugin, 0, "{not json").unwrap_err().to_string();
    assert!(bad.contains("bad parameters"), "{bad}");
}

#[test]
fn a_plugin_with_thread_local_destructors_is_swapped_and_unloaded_safely() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(library_name("deformgen-plugin-probe"));
    std::fs::copy(probe_v1(), &path).unwrap();
    let hot = HotPlugin::load(&path, PluginKind::Perturb).unwrap();
    let (v1, refresh) = hot.for_next_job();
    assert!(matches!(refresh, Refresh::Unchanged));
    // A thread that keeps a thread-local of version 1 alive past its unloading.
    let (go, wait) = std::sync::mpsc::channel::<()>();
    let keeper = {
        let v1 = v1.clone();
        std::thread::spawn(move || {
            call(&v1, 1, "{}").unwrap();
            drop(v1);
            wait.recv().unwrap();
        })
    };
    call(&v1, 0, "{}").unwrap();
    replace(&path, &builds().probe_v2);
    let (v2, refresh) = hot.for_next_job();
    assert!(
        matches!(&refresh, Refresh::Swapped { previous } if previous == "1"),
        "{refresh:?}"
    );
    assert_eq!(
        v2.version(),
        "2",
        "the new code runs, not the old one still mapped"
    );
    call(&v2, 4, "{}").unwrap();
    drop(v1);
    // Version 1 is released; its thread-local destructor runs when the keeper exits.
    go.send(()).unwrap();
    keeper.join().unwrap();
    // A build that does not load leaves the running one in place.
    std::fs::write(dir.path().join("broken.so"), "broken").unwrap();
    replace(&path, &dir.path().join("broken.so"));
    let (still, refresh) = hot.for_next_job();
    assert!(matches!(refresh, Refresh::Kept(_)), "{refresh:?}");
    assert_eq!(still.version(), "2");
}

/// The rope task with `extra` appended, in a temporary folder.
fn rope_task_with(dir: &Path, extra: &str) -> PathBuf {
    let assets = Path::new(WORKSPACE).join("assets");
    let text = std::fs::read_to_string(assets.join("tasks/rope.toml"))
        .unwrap()
        .replace("../objects/", &format!("{}/objects/", assets.display()));
    let path = dir.join("rope.toml");
    std::fs::write(&path, format!("{text}\n{extra}\n")).unwrap();
    path
}

/// The lines of an index.jsonl.
fn index_lines(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("index.jsonl"))
        .unwrap_or_default()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn perturb(task: &Path, strategy: &Path, count: u64, out: &Path) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args(["perturb", "--task"])
        .arg(task)
        .arg("--strategy")
        .arg(strategy)
        .args(["--count", &count.to_string(), "--workers", "1", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    command
}

#[test]
fn a_run_of_more_states_than_a_run_holds_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let task = rope_task_with(dir.path(), "");
    let out = dir.path().join("states");
    let run = perturb(&task, &probe_v1(), 100_000_000_000, &out)
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("100000000000 states asked; a run holds at most 10000000"),
        "{stderr}"
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_failing_or_panicking_job_is_recorded_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let task = rope_task_with(
        dir.path(),
        "[strategies.probe]\nfail_index = 1\npanic_index = 2",
    );
    let out = dir.path().join("states");
    let run = perturb(&task, &probe_v1(), 4, &out).output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(
        stderr.contains("state 1 failed: plugin probe 1 failed: asked to fail"),
        "{stderr}"
    );
    assert!(
        stderr.contains("state 2 failed: plugin probe 1 panicked"),
        "{stderr}"
    );
    let lines = index_lines(&out);
    assert_eq!(lines.len(), 4);
    let failed: Vec<u64> = lines
        .iter()
        .filter(|l| l.get("error").is_some())
        .map(|l| l["index"].as_u64().unwrap())
        .collect();
    assert_eq!(failed.len(), 2);
    assert!(failed.contains(&1) && failed.contains(&2));
    assert!(out.join("state_000000.npy").is_file() && out.join("state_000003.npy").is_file());
    assert!(!out.join("state_000001.npy").exists());
    for line in lines.iter().filter(|l| l.get("error").is_none()) {
        for field in [
            "seed",
            "strategy",
            "plugin",
            "parameters",
            "plausibility",
            "wall_time_s",
        ] {
            assert!(line.get(field).is_some(), "{field} missing from {line}");
        }
        assert_eq!(line["plugin"]["name"], "probe");
        assert_eq!(line["parameters"]["strategy"]["fail_index"], 1);
    }
}

/// The rope task whose probe holds state `index` (its `gate_index`).
fn gated_task(dir: &Path, index: u64) -> PathBuf {
    rope_task_with(dir, &format!("[strategies.probe]\ngate_index = {index}"))
}

#[test]
fn a_plugin_rebuilt_during_a_run_takes_over_between_two_states() {
    let dir = tempfile::tempdir().unwrap();
    // State 1 is held in version 1's call while the library is replaced.
    let task = gated_task(dir.path(), 1);
    let library = dir.path().join(library_name("deformgen-plugin-probe"));
    std::fs::copy(probe_v1(), &library).unwrap();
    let out = dir.path().join("states");
    let held = Held::start(perturb(&task, &library, 10, &out), PROBE_HOLDS);
    replace(&library, &builds().probe_v2);
    let (status, stderr) = held.release();
    assert!(status.success(), "{stderr}");
    let mut lines = index_lines(&out);
    lines.sort_by_key(|l| l["index"].as_u64().unwrap());
    let indices: Vec<u64> = lines.iter().map(|l| l["index"].as_u64().unwrap()).collect();
    assert_eq!(indices, (0..10).collect::<Vec<_>>(), "every state once");
    let versions: Vec<&str> = lines
        .iter()
        .map(|l| l["plugin"]["version"].as_str().unwrap())
        .collect();
    // One worker: states 0 and 1 began under version 1, every later one under 2.
    let mut expected = vec!["1"; 2];
    expected.extend(["2"; 8]);
    assert_eq!(versions, expected);
    assert!(
        stderr.contains("plugin swapped: version 1 -> 2"),
        "{stderr}"
    );
}

#[test]
fn a_killed_run_resumes_to_exactly_the_states_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    // Killed while state 2 is held: states 0 and 1 are written or being written.
    let task = gated_task(dir.path(), 2);
    let out = dir.path().join("states");
    let mut held = Held::start(perturb(&task, &probe_v1(), 6, &out), PROBE_HOLDS);
    held.child.kill().unwrap();
    held.child.wait().unwrap();
    let before = index_lines(&out).len();
    assert!(before <= 2, "{before} states before the held one");
    // The rerun's standard input is closed: its held call goes straight on.
    let run = perturb(&task, &probe_v1(), 6, &out).output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let text = String::from_utf8_lossy(&run.stdout);
    assert!(text.contains(&format!("already there: {before}")), "{text}");
    let lines = index_lines(&out);
    let mut indices: Vec<u64> = lines.iter().map(|l| l["index"].as_u64().unwrap()).collect();
    indices.sort_unstable();
    assert_eq!(indices, (0..6).collect::<Vec<_>>());
    let files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let states = files.iter().filter(|f| f.starts_with("state_")).count();
    assert_eq!(states, 6, "{files:?}");
    assert_eq!(
        files.len(),
        9,
        "only the states, the source, the inputs and the index: {files:?}"
    );
    for i in 0..6 {
        let bytes = std::fs::read(out.join(format!("state_{i:06}.npy"))).unwrap();
        let array = npyz::NpyFile::new(&bytes[..]).unwrap();
        assert_eq!(array.shape()[1], 3);
        assert!(
            array
                .into_vec::<f32>()
                .unwrap()
                .iter()
                .all(|v| v.is_finite())
        );
    }
}
