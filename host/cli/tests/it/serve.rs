//! `deformgen serve` as a user drives it: plugins listed, loaded and
//! swapped over the control service between jobs, and the particle stream
//! watched by two Python subscribers at once; a user other than the
//! host's cannot attach.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use crate::common::{Background, probe_build, unique};

fn deformgen(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen")
}

fn ok(args: &[&str]) -> String {
    let out = deformgen(args);
    assert!(
        out.status.success(),
        "deformgen {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into()
}

fn refused(args: &[&str]) -> String {
    let out = deformgen(args);
    assert!(!out.status.success(), "deformgen {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into()
}

/// Probe versions 1 and 2.
fn probes() -> &'static (PathBuf, PathBuf) {
    static PROBES: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    PROBES.get_or_init(|| {
        (
            probe_build("probe", &[]),
            probe_build("v2", &[("DEFORMGEN_PROBE_VERSION", "2")]),
        )
    })
}

/// A host serving `run` with `load` loaded, its jobs writing under `root`.
fn serve_under(run: &str, load: &Path, root: &Path) -> Background {
    let mut command = Command::new(env!("CARGO_BIN_EXE_deformgen"));
    command
        .args(["serve", "--task", "rope", "--run", run, "--jobs-root"])
        .arg(root)
        .arg("--load")
        .arg(load);
    Background::start(command, "serving")
}

/// A host serving `run` with `load` loaded, for tests whose jobs write nothing.
fn serve(run: &str, load: &Path) -> Background {
    serve_under(run, load, &std::env::temp_dir())
}

/// The plugin versions of a perturbation folder's index, in index order.
fn versions(dir: &Path) -> Vec<String> {
    std::fs::read_to_string(dir.join("index.jsonl"))
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            v["plugin"]["version"].as_str().unwrap().to_string()
        })
        .collect()
}

/// Runs a two-state perturb job with the plugin registered as `probe`; gives its summary.
fn perturb_job(run: &str, out: &Path) -> String {
    ok(&[
        "job",
        "--run",
        run,
        "perturb",
        "--plugin",
        "probe",
        "--states",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--wait",
    ])
}

#[test]
fn a_plugin_swapped_on_a_running_host_is_the_one_the_next_job_uses() {
    let (v1, v2) = probes();
    let run = unique("swap");
    let out = tempfile::tempdir().unwrap();
    let mut host = serve_under(&run, v1, out.path());
    let listed = ok(&["plugins", "list", "--run", &run]);
    assert!(listed.starts_with("probe\tperturb\tprobe 1\t"), "{listed}");
    let first = out.path().join("first");
    let summary = perturb_job(&run, &first);
    assert!(summary.contains("\"version\": \"1\""), "{summary}");
    assert_eq!(versions(&first), ["1", "1"]);
    let swapped = ok(&[
        "plugins",
        "swap",
        "--run",
        &run,
        "probe",
        v2.to_str().unwrap(),
    ]);
    assert!(swapped.contains("probe: 1 replaced by 2"), "{swapped}");
    let second = out.path().join("second");
    perturb_job(&run, &second);
    assert_eq!(versions(&second), ["2", "2"]);
    let status = ok(&["status", "--run", &run]);
    assert!(status.contains("\"state\": \"done\""), "{status}");
    // Bad requests are refused with a message, and the host goes on.
    let e = refused(&[
        "plugins",
        "swap",
        "--run",
        &run,
        "nosuch",
        v2.to_str().unwrap(),
    ]);
    assert!(
        e.contains("no plugin is loaded as 'nosuch'") && e.contains("probe"),
        "{e}"
    );
    let e = refused(&["plugins", "load", "--run", &run, v1.to_str().unwrap()]);
    assert!(e.contains("already loaded as 'probe'"), "{e}");
    let e = refused(&["plugins", "load", "--run", &run, "/no/such/lib.so"]);
    assert!(e.contains("/no/such/lib.so"), "{e}");
    let e = refused(&[
        "job", "--run", &run, "perturb", "--plugin", "none", "--states", "1", "--out", "/tmp/x",
    ]);
    assert!(e.contains("no plugin is loaded as 'none'"), "{e}");
    // Outside the jobs root (another temporary folder): refused, nothing written.
    let elsewhere = tempfile::tempdir().unwrap();
    let outside = elsewhere.path().join("out");
    let e = refused(&[
        "job",
        "--run",
        &run,
        "perturb",
        "--plugin",
        "probe",
        "--states",
        "1",
        "--out",
        outside.to_str().unwrap(),
    ]);
    assert!(
        e.contains("outside the jobs root") && e.contains("serve --jobs-root"),
        "{e}"
    );
    assert!(!outside.exists());
    ok(&["plugins", "list", "--run", &run]);
    ok(&["stop", "--run", &run]);
    let exit = host.child.wait().unwrap();
    assert!(exit.success());
}

#[test]
fn a_host_killed_with_sigkill_leaves_nothing_that_stops_the_next() {
    let (v1, _) = probes();
    let run = unique("killed");
    let mut host = serve(&run, v1);
    ok(&["plugins", "list", "--run", &run]);
    // SIGKILL: no destructor runs, so the services' files stay in shared memory.
    host.child.kill().unwrap();
    host.child.wait().unwrap();
    let mut next = serve(&run, v1);
    let listed = ok(&["plugins", "list", "--run", &run]);
    assert!(listed.starts_with("probe\tperturb\tprobe 1\t"), "{listed}");
    ok(&["stop", "--run", &run]);
    assert!(next.child.wait().unwrap().success());
}

#[test]
fn a_host_that_is_not_running_is_named() {
    let run = unique("nohost");
    let e = refused(&["status", "--run", &run, "--timeout", "2"]);
    assert!(
        e.contains(&format!("deformgen/{run}/control")) && e.contains("deformgen serve"),
        "{e}"
    );
}

#[test]
fn two_watchers_both_see_every_frame_of_a_replay() {
    let (v1, _) = probes();
    let run = unique("watch");
    let _host = serve(&run, v1);
    let frames = 45;
    let frames_text = frames.to_string();
    let watch = [
        "-m",
        "deformgen_policy.watch",
        "--run",
        &run,
        "--frames",
        &frames_text,
    ];
    let mut watchers = [
        Background::python(&watch, "ready"),
        Background::python(&watch, "ready"),
    ];
    let summary = ok(&[
        "job",
        "--run",
        &run,
        "replay",
        "--frames",
        &frames_text,
        "--wait",
    ]);
    assert!(
        summary.contains(&format!("\"published\": {frames}")),
        "{summary}"
    );
    for watcher in &mut watchers {
        let seen: Vec<serde_json::Value> = watcher
            .lines
            .by_ref()
            .map(|l| serde_json::from_str(&l.unwrap()).unwrap())
            .collect();
        let indices: Vec<u64> = seen.iter().map(|f| f["frame"].as_u64().unwrap()).collect();
        assert_eq!(
            indices,
            (0..frames as u64).collect::<Vec<_>>(),
            "every frame, in order"
        );
        let particles = seen[0]["particles"].as_u64().unwrap();
        assert!(particles > 100, "{particles}");
        assert!(seen.iter().all(|f| f["job"] == 1));
        assert!(watcher.child.wait().unwrap().success());
    }
    ok(&["stop", "--run", &run]);
}

/// `nobody`'s uid and gid on Debian and most Linux systems.
const NOBODY: u32 = 65534;

/// Whether this test process runs as root (a file it makes is root's).
fn running_as_root() -> bool {
    use std::os::unix::fs::MetadataExt as _;
    let file = tempfile::NamedTempFile::new().unwrap();
    file.as_file().metadata().unwrap().uid() == 0
}

/// The iceoryx2 files and folders root owns (other tests' included):
/// each path, its permission bits, and whether it is a folder.
fn roots_iceoryx2_files() -> Vec<(PathBuf, u32, bool)> {
    fn visit(path: &Path, found: &mut Vec<(PathBuf, u32, bool)>) {
        use std::os::unix::fs::MetadataExt as _;
        // Another test's file may go while this one looks.
        let Ok(meta) = std::fs::symlink_metadata(path) else {
            return;
        };
        if meta.uid() != 0 {
            return;
        }
        found.push((path.into(), meta.mode() & 0o777, meta.is_dir()));
        if meta.is_dir() {
            for entry in std::fs::read_dir(path).into_iter().flatten().flatten() {
                visit(&entry.path(), found);
            }
        }
    }
    let mut found = Vec::new();
    visit(Path::new("/tmp/iceoryx2"), &mut found);
    for entry in std::fs::read_dir("/dev/shm").unwrap().flatten() {
        if entry.file_name().to_string_lossy().starts_with("iox2_") {
            visit(&entry.path(), &mut found);
        }
    }
    found
}

#[test]
fn a_process_of_another_user_cannot_attach_to_the_hosts_services() {
    use std::os::unix::fs::PermissionsExt as _;
    use std::os::unix::process::CommandExt as _;
    // Running a process as another uid takes root, which CI has.
    if !running_as_root() {
        eprintln!("skipped: starting a process as another user needs root");
        return;
    }
    let (v1, _) = probes();
    let run = unique("uid");
    let _host = serve(&run, v1);
    // The binary where `nobody` can run it, whatever the checkout's folders allow.
    let bin = tempfile::tempdir().unwrap();
    std::fs::set_permissions(bin.path(), std::fs::Permissions::from_mode(0o755)).unwrap();
    let copy = bin.path().join("deformgen");
    std::fs::copy(env!("CARGO_BIN_EXE_deformgen"), &copy).unwrap();
    let as_nobody = |args: &[&str]| {
        Command::new(&copy)
            .args(args)
            .uid(NOBODY)
            .gid(NOBODY)
            .output()
            .expect("run deformgen as nobody")
    };
    let schemas = as_nobody(&["schemas"]);
    assert!(schemas.status.success(), "nobody can run the binary");
    let status = as_nobody(&["status", "--run", &run, "--timeout", "2"]);
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(!status.status.success(), "nobody was let in:\n{stderr}");
    assert!(
        stderr.contains(&format!("control service 'deformgen/{run}/control'")),
        "{stderr}"
    );
    // The same binary, as the host's user, is answered.
    let owner = Command::new(&copy)
        .args(["status", "--run", &run])
        .output()
        .unwrap();
    assert!(owner.status.success(), "{owner:?}");
    // What keeps others out: every file the services use is for the
    // owner alone, and no folder lets others in. iceoryx2's node counter
    // is shared by every user of the machine by design: it holds the next
    // node number and none of a service's data.
    let files = roots_iceoryx2_files();
    assert!(files.iter().any(|(p, ..)| p.starts_with("/dev/shm")));
    let counter = |path: &Path| path.to_string_lossy().ends_with(".global_mgmt");
    for (path, mode, is_dir) in files.into_iter().filter(|(p, ..)| !counter(p)) {
        let others = match is_dir {
            true => mode & 0o007,
            false => mode & 0o077,
        };
        assert_eq!(others, 0, "{} has mode {mode:o}", path.display());
    }
    ok(&["stop", "--run", &run]);
}
