//! Plugins as processes over iceoryx2, as a user meets them: a library
//! served by `deformgen plugin-host`, the Python SDK's servers and its
//! numpy warp, processes that die, crash or hang mid-run, a process
//! replaced under its name between two states, and answers the host must
//! refuse.

use crate::common::{Background, Held, all_plugins, deformgen, output_text, python, unique};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// The rope's states of these tests: small runs of a cheap strategy.
const STRATEGY: &str = "particle-noise";

fn plugins_dir() -> String {
    all_plugins().display().to_string()
}

/// `deformgen plugin-host LIBRARY --as NAME --run RUN EXTRA...`, once it serves.
fn plugin_host(library: &str, name: &str, run: &str, extra: &[&str]) -> Background {
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args([
            "plugin-host",
            library,
            "--as",
            name,
            "--run",
            run,
            "--plugins",
        ])
        .arg(plugins_dir())
        .args(extra);
    Background::start(command, "serving")
}

/// `tests/python/plugin_peer.py MODE NAME RUN [VERSION]`, once it serves.
fn peer(mode: &str, name: &str, run: &str, version: &str) -> Background {
    let script = Path::new(crate::common::WORKSPACE).join("tests/python/plugin_peer.py");
    Background::python(
        &[script.to_str().unwrap(), mode, name, run, version],
        "serving",
    )
}

/// `perturb` of the rope with `strategy`, `count` states, one worker, into `out`.
fn perturb_args(strategy: &str, run: &str, count: u64, out: &Path, extra: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = [
        "perturb",
        "--task",
        "rope",
        "--strategy",
        strategy,
        "--run",
        run,
        "--workers",
        "1",
        "--count",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    args.push(count.to_string());
    args.push("--out".into());
    args.push(out.display().to_string());
    args.push("--plugins".into());
    args.push(plugins_dir());
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

fn perturb(
    strategy: &str,
    run: &str,
    count: u64,
    out: &Path,
    extra: &[&str],
) -> std::process::Output {
    let args = perturb_args(strategy, run, count, out, extra);
    deformgen(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

/// `warp --task rope` of the states in `states` with `method`, into `out`.
fn warp_task_args(
    method: &str,
    run: &str,
    states: &Path,
    out: &Path,
    extra: &[&str],
) -> Vec<String> {
    let mut args: Vec<String> = ["warp", "--task", "rope", "--method", method, "--run", run]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for (flag, path) in [("--states", states), ("--out", out)] {
        args.push(flag.into());
        args.push(path.display().to_string());
    }
    args.push("--plugins".into());
    args.push(plugins_dir());
    args.extend(extra.iter().map(|s| s.to_string()));
    args
}

/// A command running `args` with standard error piped, for [`Held`].
fn held_command(args: Vec<String>) -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    command
}

/// The index lines of a run, by state, as JSON.
fn index(out: &Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(out.join("index.jsonl")).unwrap_or_default();
    text.lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The files of `dir` ending in `.npy`, sorted.
fn arrays(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "npy"))
        .collect();
    files.sort();
    files
}

/// Asserts that `a` and `b` hold the same `.npy` files, byte for byte.
fn same_arrays(a: &Path, b: &Path) {
    let (fa, fb) = (arrays(a), arrays(b));
    let names = |f: &[PathBuf]| -> Vec<_> {
        f.iter()
            .map(|p| p.file_name().unwrap().to_owned())
            .collect()
    };
    assert_eq!(
        names(&fa),
        names(&fb),
        "{} and {}",
        a.display(),
        b.display()
    );
    for (x, y) in fa.iter().zip(&fb) {
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs from {}",
            x.display(),
            y.display()
        );
    }
}

/// A library run of the strategy, made once per test binary: what every
/// process run must reproduce.
fn library_run() -> &'static Path {
    static RUN: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = perturb(STRATEGY, "unused", 3, dir.path(), &[]);
        assert!(out.status.success(), "{}", output_text(&out));
        dir
    })
    .path()
}

#[test]
fn a_library_served_out_of_process_gives_the_same_files() {
    let run = unique("same");
    let _strategy = plugin_host(STRATEGY, "noise", &run, &[]);
    let dir = tempfile::tempdir().unwrap();
    let states = dir.path().join("states");
    let out = perturb("iox2:noise", &run, 3, &states, &[]);
    assert!(out.status.success(), "{}", output_text(&out));
    same_arrays(library_run(), &states);
    for (a, b) in index(library_run()).iter().zip(index(&states)) {
        for key in [
            "index",
            "seed",
            "plugin",
            "parameters",
            "file",
            "plausibility",
            "answer",
            "frames",
        ] {
            assert_eq!(a[key], b[key], "{key}");
        }
        assert_eq!(b["strategy"], "iox2:noise");
    }
    // The warps of those states, through the library and through plugin-host.
    let _warp = plugin_host("local-rigid", "lr", &run, &[]);
    let by_library = dir.path().join("warped-library");
    let by_process = dir.path().join("warped-process");
    for (method, into) in [("local-rigid", &by_library), ("iox2:lr", &by_process)] {
        let out = deformgen(&[
            "warp",
            "--task",
            "rope",
            "--states",
            states.to_str().unwrap(),
            "--method",
            method,
            "--run",
            &run,
            "--plugins",
            &plugins_dir(),
            "--out",
            into.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{method}: {}", output_text(&out));
    }
    same_arrays(&by_library, &by_process);
}

/// The bare `warp` of `states` (source, target, trajectory) with `method`
/// in run `run`, into `into`, with `extra` options.
fn bare_warp(
    method: &str,
    states: &[PathBuf; 3],
    run: &str,
    into: &Path,
    extra: &[&str],
) -> std::process::Output {
    let [source, target, trajectory] = states.each_ref().map(|p| p.to_str().unwrap());
    let plugins = plugins_dir();
    let mut args = vec![
        "warp",
        "--source-state",
        source,
        "--target-state",
        target,
        "--trajectory",
        trajectory,
        "--phases",
        "none",
        "--method",
        method,
        "--run",
        run,
        "--plugins",
        &plugins,
        "--out",
        into.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    deformgen(&args)
}

/// A source state without ties between neighbour distances (the rope's
/// rest lattice has them), a target moved rigidly and deformed, and the
/// demonstration's trajectory, as `.npy` files in `dir`.
fn untied_states(dir: &Path) -> [PathBuf; 3] {
    let paths = ["source.npy", "target.npy", "trajectory.npy"].map(|f| dir.join(f));
    let script = format!(
        r#"
import json, numpy as np
rng = np.random.default_rng(7)
src = np.load("{lib}/source.npy").astype(np.float64)
src += rng.normal(0, 4e-4, src.shape)
c = src.mean(axis=0)
a = 0.3
r = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
tgt = (src - c) @ r.T + c + [0.03, -0.02, 0.0] + rng.normal(0, 2e-3, src.shape)
np.save("{s}", src.astype(np.float32)); np.save("{t}", tgt.astype(np.float32))
demo = json.load(open("{demo}"))
np.save("{tr}", np.array(demo["commands"], dtype=np.float32))
"#,
        lib = library_run().display(),
        s = paths[0].display(),
        t = paths[1].display(),
        tr = paths[2].display(),
        demo = Path::new(crate::common::WORKSPACE)
            .join("assets/demos/rope.json")
            .display(),
    );
    let out = Command::new(python())
        .args(["-c", &script])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", output_text(&out));
    paths
}

#[test]
fn the_numpy_warp_gives_the_rust_plugins_trajectory() {
    let run = unique("numpy");
    let _numpy = Background::python(
        &[
            "-m",
            "deformgen_policy.numpy_warp",
            "--as",
            "np",
            "--run",
            &run,
        ],
        "serving",
    );
    let dir = tempfile::tempdir().unwrap();
    let states = untied_states(dir.path());
    for (k, decay, preset) in [
        ("5", "none", "default"),
        ("40", "exp:0.02", "released"),
        ("5", "linear", "released"),
    ] {
        let mut warped = Vec::new();
        for method in ["local-rigid", "iox2:np"] {
            let into = dir
                .path()
                .join(format!("{}-{k}-{preset}.npy", method.replace(':', "_")));
            let options = ["--k", k, "--decay", decay, "--preset", preset];
            let out = bare_warp(method, &states, &run, &into, &options);
            assert!(out.status.success(), "{method}: {}", output_text(&out));
            warped.push(into);
        }
        let script = format!(
            r#"
import numpy as np
a, b = np.load("{a}"), np.load("{b}")
assert a.shape == b.shape, (a.shape, b.shape)
dp = np.abs(a[:, :3] - b[:, :3]).max()
qa, qb = a[:, 3:7].astype(np.float64), b[:, 3:7].astype(np.float64)
# The turn between them: the vector part of conj(qa) qb, which arccos of a
# float32 dot product would drown in rounding.
v = qa[:, :1] * qb[:, 1:] - qb[:, :1] * qa[:, 1:] - np.cross(qa[:, 1:], qb[:, 1:])
da = (2 * np.arcsin(np.linalg.norm(v, axis=1).clip(0, 1))).max()
moved = np.abs(a[:, :3] - np.load("{tr}")[:, :3]).max()
print(dp, da, moved)
assert dp < 1e-5 and da < 1e-5 and moved > 1e-2, (dp, da, moved)
"#,
            a = warped[0].display(),
            b = warped[1].display(),
            tr = states[2].display(),
        );
        let out = Command::new(python())
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "k {k}, {decay}, {preset}: {}",
            output_text(&out)
        );
    }
}

#[test]
fn a_process_that_dies_crashes_or_hangs_costs_one_state() {
    for fault in ["kill", "segfault", "abort", "hang"] {
        let run = unique(fault);
        let name = format!("faulty-{fault}");
        let mut faulty = plugin_host(
            STRATEGY,
            &name,
            &run,
            &["--fault", fault, "--fault-at", "2"],
        );
        let dir = tempfile::tempdir().unwrap();
        let strategy = format!("iox2:{name}");
        let limits = ["--plugin-timeout-ms", "1500", "--plugin-wait-ms", "0"];
        let out = perturb(&strategy, &run, 3, dir.path(), &limits);
        let text = output_text(&out);
        assert!(!out.status.success(), "{fault}: {text}");
        assert!(
            text.contains("none came back within 0 ms"),
            "{fault}: {text}"
        );
        let lines = index(dir.path());
        assert_eq!(lines.len(), 2, "{fault}: {text}");
        assert_eq!(lines[0]["file"], "state_000000.npy");
        let reason = lines[1]["error"].as_str().unwrap_or_default().to_string();
        let expected = if fault == "hang" {
            "no answer within 1500 ms"
        } else {
            "died"
        };
        assert!(reason.contains(expected), "{fault}: {reason}");
        let _ = faulty.child.kill();
        let _ = faulty.child.wait();
        // A rerun with a live process makes the failed state and the rest.
        let _live = plugin_host(STRATEGY, &name, &run, &[]);
        let out = perturb(&strategy, &run, 3, dir.path(), &[]);
        assert!(out.status.success(), "{fault}: {}", output_text(&out));
        same_arrays(library_run(), dir.path());
    }
}

/// Runs `args` (a run using `iox2:MODE` in `run`, held before state
/// `before` by `command`'s hook) while a second Python process of `mode`
/// takes the name over from the first at that point; checks the swap was
/// told and the first process retired. Returns each index line's version.
fn versions_across_a_swap(
    mode: &str,
    run: &str,
    args: Vec<String>,
    command: &str,
    before: u64,
    out: &Path,
) -> Vec<String> {
    let mut first = peer(mode, mode, run, "1.0.0");
    let held = Held::start(
        held_command(args),
        &format!("{command}: holding before state {before}"),
    );
    let mut second = peer(mode, mode, run, "2.0.0");
    let (status, said) = held.release();
    assert!(status.success(), "{said}");
    assert!(
        said.contains("plugin swapped: version 1.0.0 -> 2.0.0"),
        "{said}"
    );
    let ended = first.lines.next().and_then(Result::ok).unwrap_or_default();
    assert_eq!(ended, "ended: retired");
    let _ = second.child.kill();
    index(out)
        .iter()
        .map(|l| l["plugin"]["version"].as_str().unwrap().to_string())
        .collect()
}

#[test]
fn a_process_that_takes_the_name_over_serves_the_next_state() {
    let run = unique("swap");
    let dir = tempfile::tempdir().unwrap();
    let args = perturb_args(
        "iox2:lift",
        &run,
        4,
        dir.path(),
        &["--hold-before-state", "2"],
    );
    let versions = versions_across_a_swap("lift", &run, args, "perturb", 2, dir.path());
    assert_eq!(versions, ["1.0.0", "1.0.0", "2.0.0", "2.0.0"]);
}

#[test]
fn answers_the_host_cannot_use_fail_the_state_and_bad_names_write_nothing() {
    let run = unique("bad");
    // A perturbation one particle short, and one answering a warp.
    for (mode, says) in [
        ("bad-count", "answered badly: it edited"),
        ("wrong-kind", "a response of the wrong kind"),
    ] {
        let _peer = peer(mode, mode, &run, "0.1.0");
        let dir = tempfile::tempdir().unwrap();
        let out = perturb(&format!("iox2:{mode}"), &run, 1, dir.path(), &[]);
        assert!(out.status.success(), "{mode}: {}", output_text(&out));
        let lines = index(dir.path());
        assert!(
            lines[0]["error"].as_str().unwrap().contains(says),
            "{mode}: {lines:?}"
        );
        assert!(!dir.path().join("state_000000.npy").exists());
    }
    // A warp with NaN in its trajectory, and one that raises.
    let dir = tempfile::tempdir().unwrap();
    let states = untied_states(dir.path());
    for (mode, says) in [
        ("nan-warp", "non-finite value"),
        ("raise", "RuntimeError: this warp always fails"),
    ] {
        let _peer = peer(mode, mode, &run, "0.1.0");
        let into = dir.path().join("out.npy");
        let out = bare_warp(&format!("iox2:{mode}"), &states, &run, &into, &[]);
        let text = output_text(&out);
        assert!(
            !out.status.success() && text.contains(says),
            "{mode}: {text}"
        );
        assert!(!into.exists(), "{mode}");
    }
    // A process of the other kind.
    let _warp = plugin_host("identity", "a-warp", &run, &[]);
    let out = perturb("iox2:a-warp", &run, 1, &dir.path().join("kind"), &[]);
    let text = output_text(&out);
    assert!(
        !out.status.success()
            && text.contains("is a `warp` plugin, but a `perturb` plugin was asked for"),
        "{text}"
    );
    assert!(!dir.path().join("kind").exists());
    // Another layout on the service: refused at connection, with the fix.
    let _layout = peer("wrong-layout", "layout", &run, "0.1.0");
    let out = perturb("iox2:layout", &run, 1, &dir.path().join("layout"), &[]);
    let text = output_text(&out);
    assert!(
        !out.status.success()
            && text.contains("carries other payload types")
            && text.contains("deformgen schemas"),
        "{text}"
    );
    assert!(!dir.path().join("layout").exists());
    // A name nobody serves.
    let out = perturb("iox2:nobody", &run, 1, &dir.path().join("nobody"), &[]);
    let text = output_text(&out);
    assert!(
        !out.status.success()
            && text.contains(&format!(
                "no plugin process serves 'deformgen/{run}/plugin/nobody'"
            )),
        "{text}"
    );
    assert!(!dir.path().join("nobody").exists());
    let out = perturb("iox2:", &run, 1, &dir.path().join("empty"), &[]);
    assert!(
        output_text(&out).contains("names no process"),
        "{}",
        output_text(&out)
    );
}

#[cfg(feature = "bench")]
#[test]
fn the_plugin_benchmark_times_every_path() {
    let out = deformgen(&[
        "bench",
        "plugins",
        "--particles",
        "500",
        "--frames",
        "30",
        "--calls",
        "20",
        "--warmup",
        "2",
        "--plugins",
        &plugins_dir(),
        "--python",
        &python(),
        "--json",
    ]);
    assert!(out.status.success(), "{}", output_text(&out));
    let rows: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let paths: Vec<(String, String)> = rows
        .iter()
        .map(|r| {
            (
                r["plugin"].as_str().unwrap().into(),
                r["path"].as_str().unwrap().into(),
            )
        })
        .collect();
    for (plugin, path) in [
        ("particles", "publish"),
        ("identity", "in-process"),
        ("identity", "plugin-host"),
        ("local-rigid", "plugin-host"),
        ("particle-noise", "plugin-host"),
        ("echo-warp", "python"),
        ("local-rigid", "python"),
        ("echo-perturb", "python"),
    ] {
        assert!(
            paths.contains(&(plugin.into(), path.into())),
            "{plugin} {path}: {paths:?}"
        );
    }
    for r in &rows {
        let (p50, p99) = (r["p50_us"].as_f64().unwrap(), r["p99_us"].as_f64().unwrap());
        assert!(p50 > 0.0 && p50 <= p99, "{r}");
    }
}

#[test]
fn a_run_waits_for_a_process_to_come_back_under_the_name() {
    let run = unique("back");
    let name = "comes-back";
    let mut dying = plugin_host(
        STRATEGY,
        name,
        &run,
        &["--fault", "kill", "--fault-at", "2"],
    );
    let dir = tempfile::tempdir().unwrap();
    let strategy = format!("iox2:{name}");
    let extra = ["--plugin-wait-ms", "120000", "--hold-before-state", "2"];
    let args = perturb_args(&strategy, &run, 3, dir.path(), &extra);
    // State 1 is lost with the process; the run holds before state 2.
    let held = Held::start(held_command(args), "perturb: holding before state 2");
    let _ = dying.child.wait();
    let _back = plugin_host(STRATEGY, name, &run, &[]);
    let (status, said) = held.release();
    assert!(status.success(), "{said}");
    assert!(
        said.contains("state 1 failed") && said.contains("died"),
        "{said}"
    );
    let written: Vec<_> = index(dir.path())
        .iter()
        .map(|l| l["file"].clone())
        .collect();
    assert_eq!(
        written,
        [
            serde_json::json!("state_000000.npy"),
            serde_json::Value::Null,
            serde_json::json!("state_000002.npy")
        ]
    );
    // A rerun makes state 1 only.
    let out = perturb(&strategy, &run, 3, dir.path(), &[]);
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("written: 1, already there: 2"),
        "{}",
        output_text(&out)
    );
    same_arrays(library_run(), dir.path());
}

#[test]
fn a_running_host_loads_and_swaps_plugin_processes_by_name() {
    let run = unique("serve");
    let _noise = plugin_host(STRATEGY, "noise", &run, &[]);
    let jobs = tempfile::tempdir().unwrap();
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args([
            "serve",
            "--task",
            "rope",
            "--run",
            &run,
            "--load",
            "iox2:noise",
        ])
        .arg("--jobs-root")
        .arg(jobs.path());
    let mut host = Background::start(command, "serving");
    let listed = deformgen(&["plugins", "list", "--run", &run]);
    let listed = output_text(&listed);
    assert!(
        listed.contains(&format!(
            "{STRATEGY}\tperturb\t{STRATEGY} 0.1.0\tiox2 service deformgen/{run}/plugin/noise"
        )),
        "{listed}"
    );
    let job = |into: &Path| {
        let out = deformgen(&[
            "job",
            "--run",
            &run,
            "perturb",
            "--plugin",
            STRATEGY,
            "--states",
            "2",
            "--out",
            into.to_str().unwrap(),
            "--wait",
        ]);
        assert!(out.status.success(), "{}", output_text(&out));
        index(into)
            .iter()
            .map(|l| l["plugin"]["version"].as_str().unwrap().to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(job(&jobs.path().join("first")), ["0.1.0", "0.1.0"]);
    let _lift = peer("lift", "lift", &run, "3.0.0");
    let swapped = deformgen(&["plugins", "swap", "--run", &run, STRATEGY, "iox2:lift"]);
    let text = output_text(&swapped);
    assert!(
        swapped.status.success() && text.contains("0.1.0 replaced by 3.0.0"),
        "{text}"
    );
    assert_eq!(job(&jobs.path().join("second")), ["3.0.0", "3.0.0"]);
    let gone = deformgen(&["plugins", "load", "--run", &run, "iox2:nobody"]);
    assert!(
        output_text(&gone).contains("no plugin process serves"),
        "{}",
        output_text(&gone)
    );
    assert!(deformgen(&["stop", "--run", &run]).status.success());
    assert!(host.child.wait().unwrap().success());
}

/// The warp call that state 1's synthesis makes first (each state's makes
/// two: the grasp pose, then the manipulation).
const WARP_CALL_OF_STATE_1: &str = "3";

#[test]
fn a_warp_process_that_dies_costs_one_trajectory_and_a_rerun_makes_it() {
    let run = unique("warp-dies");
    let name = "dying-warp";
    let mut dying = plugin_host(
        "local-rigid",
        name,
        &run,
        &["--fault", "kill", "--fault-at", WARP_CALL_OF_STATE_1],
    );
    let dir = tempfile::tempdir().unwrap();
    let method = format!("iox2:{name}");
    let extra = ["--plugin-wait-ms", "120000", "--hold-before-state", "2"];
    let args = warp_task_args(&method, &run, library_run(), dir.path(), &extra);
    // State 1 is lost with the process; the stage holds before state 2.
    let held = Held::start(held_command(args), "warp: holding before state 2");
    let _ = dying.child.wait();
    let _back = plugin_host("local-rigid", name, &run, &[]);
    let (status, said) = held.release();
    assert!(status.success(), "{said}");
    assert!(
        said.contains("state 1: warp failed") && said.contains("died"),
        "{said}"
    );
    let lines = index(dir.path());
    let files: Vec<_> = lines.iter().map(|l| l["file"].clone()).collect();
    assert_eq!(
        files,
        [
            serde_json::json!("traj_000000.npy"),
            serde_json::Value::Null,
            serde_json::json!("traj_000002.npy")
        ]
    );
    assert!(lines[1]["error"].as_str().unwrap().contains("died"));
    assert!(!dir.path().join("traj_000001.npy").exists());
    // A rerun warps every state: the library's trajectories.
    let out = deformgen(
        &warp_task_args(&method, &run, library_run(), dir.path(), &[])
            .iter()
            .map(String::as_str)
            .collect::<Vec<_>>(),
    );
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("synthesised 3 trajectories"),
        "{}",
        output_text(&out)
    );
    let by_library = tempfile::tempdir().unwrap();
    let args = warp_task_args("local-rigid", &run, library_run(), by_library.path(), &[]);
    let out = deformgen(&args.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(out.status.success(), "{}", output_text(&out));
    same_arrays(by_library.path(), dir.path());
    // With nobody to come back, the stage stops and keeps what it made.
    let mut dying = plugin_host(
        "local-rigid",
        name,
        &run,
        &["--fault", "kill", "--fault-at", WARP_CALL_OF_STATE_1],
    );
    let gone = dir.path().join("gone");
    let extra = ["--plugin-wait-ms", "0"];
    let args = warp_task_args(&method, &run, library_run(), &gone, &extra);
    let out = deformgen(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let _ = dying.child.wait();
    let text = output_text(&out);
    assert!(
        !out.status.success() && text.contains("none came back within 0 ms"),
        "{text}"
    );
    let kept: Vec<_> = index(&gone).iter().map(|l| l["file"].clone()).collect();
    assert_eq!(
        kept,
        [
            serde_json::json!("traj_000000.npy"),
            serde_json::Value::Null
        ]
    );
}

#[test]
fn a_warp_process_that_takes_the_name_over_warps_the_next_state() {
    let run = unique("warp-swap");
    let dir = tempfile::tempdir().unwrap();
    let extra = ["--hold-before-state", "1"];
    let args = warp_task_args(
        "iox2:identity-warp",
        &run,
        library_run(),
        dir.path(),
        &extra,
    );
    let versions = versions_across_a_swap("identity-warp", &run, args, "warp", 1, dir.path());
    assert_eq!(versions, ["1.0.0", "2.0.0", "2.0.0"]);
}

#[test]
fn generate_records_a_failed_warp_and_makes_the_other_episodes() {
    let run = unique("gen-warp");
    let _peer = peer("fails-first", "once", &run, "0.1.0");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let plugins = plugins_dir();
    let args = [
        "generate",
        "--task",
        "rope",
        "--strategy",
        STRATEGY,
        "--warp",
        "iox2:once",
        "--run",
        &run,
        "--states",
        "2",
        "--train",
        "1",
        "--test",
        "0",
        "--cameras",
        "none",
        "--workers",
        "1",
        "--quiet",
        "--plugins",
        &plugins,
        "--out",
        out.to_str().unwrap(),
    ];
    let made = deformgen(&args);
    let text = output_text(&made);
    assert!(made.status.success(), "{text}");
    assert!(
        text.contains("state 0: warp failed") && text.contains("refused on purpose"),
        "{text}"
    );
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("stats.json")).unwrap()).unwrap();
    assert_eq!(stats["states_perturbed"], 2, "{stats}");
    assert_eq!(stats["episodes"], 1, "{stats}");
    assert_eq!(stats["warp_failures"], 1, "{stats}");
    assert_eq!(
        stats["warp_failed_states"],
        serde_json::json!([0]),
        "{stats}"
    );
    let lines = index(&out.join("trajectories"));
    assert!(
        lines[0]["error"]
            .as_str()
            .unwrap()
            .contains("refused on purpose")
    );
}
