//! What the host's tests share: plugin libraries built by cargo, run from
//! the test, into `target/plugin-tests` (apart from the build that runs
//! the tests); the Python peers; background servers; runs held by a hook.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStderr, Command, Stdio};
use std::sync::OnceLock;

/// The workspace root.
pub const WORKSPACE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

/// The file name of package `package`'s library on this platform.
pub fn library_name(package: &str) -> String {
    format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        package.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    )
}

/// Every plugin package of the workspace.
const PLUGIN_PACKAGES: [&str; 9] = [
    "deformgen-plugin-dynamics",
    "deformgen-plugin-rigid-grid",
    "deformgen-plugin-particle-noise",
    "deformgen-plugin-kinematic-field",
    "deformgen-plugin-probe",
    "deformgen-plugin-field",
    "deformgen-plugin-local-rigid",
    "deformgen-plugin-tps",
    "deformgen-plugin-identity",
];

/// Builds the plugins with `env` set and copies the libraries of
/// `packages` into `into`. Every build asks for all the plugins, so Cargo
/// resolves their dependencies' features the same way each time and a
/// later build recompiles only what `env` changes (the probe).
pub fn cargo_build(packages: &[&str], env: &[(&str, &str)], into: &Path) {
    // One build and its copies at a time: another test's build with other
    // variables would replace the probe before this one copied it.
    static BUILDING: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _one_at_a_time = BUILDING
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let target = Path::new(WORKSPACE).join("target/plugin-tests");
    let mut command = Command::new(env!("CARGO"));
    command
        .current_dir(WORKSPACE)
        .args(["build", "--quiet", "--target-dir"])
        .arg(&target);
    for p in PLUGIN_PACKAGES {
        command.args(["-p", p]);
    }
    for var in [
        "DEFORMGEN_PROBE_VERSION",
        "DEFORMGEN_PROBE_ABI",
        "DEFORMGEN_PROBE_LAYOUT",
        "DEFORMGEN_PROBE_KIND",
    ] {
        command.env_remove(var);
    }
    command.envs(env.iter().copied());
    let status = command.status().expect("run cargo");
    assert!(status.success(), "cargo build {packages:?} failed");
    std::fs::create_dir_all(into).unwrap();
    for p in packages {
        let name = library_name(p);
        std::fs::copy(target.join("debug").join(&name), into.join(&name)).unwrap();
    }
}

/// Builds the probe plugin with the build-time variables `env` into
/// `target/plugin-tests/out/<variant>`; gives the library's path.
pub fn probe_build(variant: &str, env: &[(&str, &str)]) -> PathBuf {
    let dir = Path::new(WORKSPACE)
        .join("target/plugin-tests/out")
        .join(variant);
    cargo_build(&["deformgen-plugin-probe"], env, &dir);
    dir.join(library_name("deformgen-plugin-probe"))
}

/// Builds the plugins `names` (without the `deformgen-plugin-` prefix) into `folder`.
fn build_named(names: &[&str], folder: &str) -> PathBuf {
    let into = Path::new(WORKSPACE)
        .join("target/plugin-tests/out")
        .join(folder);
    let packages: Vec<String> = names
        .iter()
        .map(|s| format!("deformgen-plugin-{s}"))
        .collect();
    let packages: Vec<&str> = packages.iter().map(String::as_str).collect();
    cargo_build(&packages, &[], &into);
    into
}

/// The four perturbation strategies.
pub const STRATEGIES: [&str; 4] = [
    "dynamics",
    "rigid-grid",
    "particle-noise",
    "kinematic-field",
];

/// The four warp methods.
pub const METHODS: [&str; 4] = ["field", "local-rigid", "tps", "identity"];

/// A folder holding the strategy plugins, built once per test binary.
pub fn strategy_plugins() -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| build_named(&STRATEGIES, "strategies"))
}

/// A folder holding the warp plugins, built once per test binary.
pub fn warp_plugins() -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| build_named(&METHODS, "warps"))
}

/// A folder holding every strategy and warp plugin, built once per test binary.
pub fn all_plugins() -> &'static Path {
    static FOLDER: OnceLock<PathBuf> = OnceLock::new();
    FOLDER.get_or_init(|| {
        let names: Vec<&str> = STRATEGIES.iter().chain(&METHODS).copied().collect();
        build_named(&names, "all")
    })
}

/// The Python that has the packages of `tests/python/requirements.txt`
/// (`DEFORMGEN_PYTHON`, else `python3`).
pub fn python() -> String {
    std::env::var("DEFORMGEN_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// How to make the LeRobot lane's Python, for messages.
pub const LEROBOT_SETUP: &str = "python3 -m venv V && V/bin/pip install -r tests/python/lerobot-requirements.txt && V/bin/pip install --no-deps ./plugins/policy-python, then set DEFORMGEN_LEROBOT_PYTHON=V/bin/python, as .ci/run does";

/// The Python that has LeRobot, torch and this package
/// (`DEFORMGEN_LEROBOT_PYTHON`; the tests that need it fail without it,
/// saying how to make it).
pub fn lerobot_python() -> String {
    std::env::var("DEFORMGEN_LEROBOT_PYTHON")
        .unwrap_or_else(|_| panic!("DEFORMGEN_LEROBOT_PYTHON is not set: {LEROBOT_SETUP}"))
}

/// Runs `tests/python/<script>` with `args` and fails with its output when it fails.
pub fn run_python(script: &str, args: &[&str]) -> String {
    run_python_in(&python(), script, args)
}

/// Runs `tests/python/<script>` with `args` under `python` and fails with
/// its output when it fails.
pub fn run_python_in(python: &str, script: &str, args: &[&str]) -> String {
    let path = Path::new(WORKSPACE).join("tests/python").join(script);
    let out = Command::new(python)
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}; set DEFORMGEN_PYTHON"));
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{script} {args:?} failed under {python} (Python packages: tests/python/requirements.txt, or for LeRobot: {LEROBOT_SETUP}):\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

/// A background process killed when dropped.
pub struct Background {
    /// The process.
    pub child: std::process::Child,
    /// Its standard output, line by line.
    pub lines: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
    /// The line it printed when ready.
    pub ready_line: String,
}

impl Background {
    /// Starts `command` with standard output piped and waits for a line
    /// containing `ready` (panics with what it printed if it exits first).
    pub fn start(command: Command, ready: &str) -> Self {
        Self::start_or_say(command, ready, "")
    }

    /// [`Self::start`], with `hint` added to the panic message.
    fn start_or_say(mut command: Command, ready: &str, hint: &str) -> Self {
        use std::io::BufRead as _;
        let mut child = command
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {command:?}: {e}"));
        let stdout = child.stdout.take().expect("piped stdout");
        let mut lines = std::io::BufReader::new(stdout).lines();
        let ready_line = loop {
            match lines.next() {
                Some(Ok(line)) if line.contains(ready) => break line,
                Some(Ok(_)) => {}
                _ => {
                    let _ = child.kill();
                    let out = child.wait_with_output().expect("wait");
                    panic!(
                        "{command:?} exited before printing '{ready}'{hint}:\n{}",
                        String::from_utf8_lossy(&out.stderr)
                    );
                }
            }
        };
        Self {
            child,
            lines,
            ready_line,
        }
    }

    /// The `ws://HOST:PORT` address its ready line names: a websocket
    /// server started on port 0 says there which port it was given.
    pub fn ws_address(&self) -> String {
        let start = self
            .ready_line
            .find("ws://")
            .unwrap_or_else(|| panic!("no ws:// address in '{}'", self.ready_line));
        self.ready_line[start..]
            .split_whitespace()
            .next()
            .expect("an address")
            .to_string()
    }

    /// Starts the Python of `python()` on `args` (a module with `-m`, or a script).
    pub fn python(args: &[&str], ready: &str) -> Self {
        let mut command = Command::new(python());
        command.args(args);
        let hint = " (install tests/python/requirements.txt, openpi-client --no-deps and plugins/policy-python into a venv and set DEFORMGEN_PYTHON to its python, as .ci/run does)";
        Self::start_or_say(command, ready, hint)
    }

    /// Starts the LeRobot lane's Python ([`lerobot_python`]) on `args`.
    pub fn lerobot(args: &[&str], ready: &str) -> Self {
        let mut command = Command::new(lerobot_python());
        command.args(args);
        Self::start_or_say(command, ready, &format!(" ({LEROBOT_SETUP})"))
    }
}

impl Drop for Background {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A name of `label` unique to this call in this test process (the
/// modules share one process), for iceoryx2 services.
pub fn unique(label: &str) -> String {
    static CALLS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("t{}-{call}-{label}", std::process::id())
}

/// Runs the `deformgen` binary with `args`.
pub fn deformgen(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_deformgen"))
        .args(args)
        .output()
        .expect("run deformgen")
}

/// A run's standard output and error, for assertion messages.
pub fn output_text(out: &std::process::Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `generate`s the rope's source demonstration alone (one training
/// episode) into `out`, with `extra` arguments.
pub fn generate_source(out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "generate", "--task", "rope", "--method", "src", "--train", "1", "--test", "0", "--quiet",
        "--out",
    ];
    args.push(out.to_str().expect("a UTF-8 path"));
    args.extend_from_slice(extra);
    deformgen(&args)
}

/// `eval`s `policy` on the rope's source state into `out`, with `extra` arguments.
pub fn eval_source(policy: &str, out: &Path, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "eval", "--task", "rope", "--states", "source", "--policy", policy, "--out",
    ];
    args.push(out.to_str().expect("a UTF-8 path"));
    args.extend_from_slice(extra);
    deformgen(&args)
}

/// A run started from `command` and known to be held where a test hook
/// holds it: its standard error was read up to the line saying so.
/// Closing the run's standard input (dropping `child.stdin`) lets it go on.
pub struct Held {
    /// The run.
    pub child: Child,
    stderr: BufReader<ChildStderr>,
    /// The standard error read so far.
    said: String,
}

impl Held {
    // The child is handed back in `Held`: `release` waits for it, and a
    // test that kills it waits too.
    #[allow(clippy::zombie_processes)]
    pub fn start(mut command: Command, says: &str) -> Self {
        let mut child = command.stdin(Stdio::piped()).spawn().unwrap();
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut said = String::new();
        loop {
            let start = said.len();
            if stderr.read_line(&mut said).unwrap() == 0 {
                let status = child.wait().unwrap();
                panic!("the run ended ({status}) before it said '{says}': {said}");
            }
            if said[start..].starts_with(says) {
                return Self {
                    child,
                    stderr,
                    said,
                };
            }
        }
    }

    /// Lets the held call go on; the run's exit status and all it wrote to standard error.
    pub fn release(mut self) -> (std::process::ExitStatus, String) {
        drop(self.child.stdin.take());
        self.stderr.read_to_string(&mut self.said).unwrap();
        (self.child.wait().unwrap(), self.said)
    }
}

/// Every file under `dir`, relative, sorted.
pub fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap().flatten() {
            if entry.path().is_dir() {
                stack.push(entry.path());
            } else {
                out.push(entry.path().strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// Asserts that `a` and `b` hold the same files with the same bytes (the
/// wall times of `index.jsonl` lines aside, and their order: parallel jobs
/// append them as they finish).
pub fn same_tree(a: &Path, b: &Path) {
    let (fa, fb) = (files(a), files(b));
    assert_eq!(
        fa,
        fb,
        "{} and {} hold different files",
        a.display(),
        b.display()
    );
    for f in fa {
        if f.ends_with("index.jsonl") {
            // The state index records each job's wall time; all else must agree.
            let entries = |root: &Path| -> Vec<String> {
                let mut lines: Vec<String> = std::fs::read_to_string(root.join(&f))
                    .unwrap()
                    .lines()
                    .map(|l| {
                        let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                        v.as_object_mut().unwrap().remove("wall_time_s");
                        v.to_string()
                    })
                    .collect();
                lines.sort();
                lines
            };
            assert_eq!(entries(a), entries(b), "{}", f.display());
            continue;
        }
        assert!(
            std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
            "{} differs between {} and {}",
            f.display(),
            a.display(),
            b.display()
        );
    }
}
