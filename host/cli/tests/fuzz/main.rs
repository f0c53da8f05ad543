//! Fuzz targets for every parser that users' files and peers' replies
//! reach: task and object TOML, `.npy` and `.ply` particle files,
//! demonstration JSON, keyframe TOML, plugin parameter JSON (through the
//! built plugins' ABI), the control service's JSON, OpenPI msgpack replies
//! and iceoryx2 policy responses. Each input must end in `Ok` or a typed
//! error: never a panic, a hang or an allocation the input sizes without
//! bound. `DEFORMGEN_FUZZ_CASES` and `DEFORMGEN_FUZZ_SEED` set the run
//! (docs/guide.md, "Testing in depth").

#[path = "../it/common.rs"]
mod common;
mod harness;

use common::WORKSPACE;
use deformgen::episode::demo::Demo;
use deformgen::episode::keyframes::Script;
use deformgen::eval::openpi::read_reply;
use deformgen::ipc::policy_client::read_response;
use deformgen::pipeline::preset::Preset;
use deformgen::pipeline::synthesis::Method;
use deformgen::plugin::resolve;
use deformgen::plugin::{CallError, Plugin};
use deformgen::serve::jobs_root::JobsRoot;
use deformgen::sim::object::ObjectSpec;
use deformgen::sim::particle_file::{
    read_particles, read_springs, read_stiffness, read_trajectory,
};
use deformgen::task::spec::{Decay, RotationMode, Task};
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::{PerturbInput, WarpInput};
use deformgen_ipc_schemas::services::control::{ControlReply, ControlRequest, Job};
use deformgen_ipc_schemas::services::policy::{MESSAGE_BYTES, PolicyResponseHeader};
use harness::{corpus, fuzz, no_panic, read_all};
use std::path::{Path, PathBuf};

const TASKS: [&str; 3] = ["rope", "toy", "cloth"];

fn assets() -> PathBuf {
    Path::new(WORKSPACE).join("assets")
}

/// The bundled files `assets/<folder>/<task><suffix>` of every task.
fn bundled(folder: &str, suffix: &str) -> Vec<PathBuf> {
    TASKS
        .iter()
        .map(|t| assets().join(folder).join(format!("{t}{suffix}")))
        .collect()
}

/// Fuzzes a reader of files: each input is written to `path`, then `read`
/// reads it; the seeds are `seeds` and the target's corpus.
fn fuzz_file(
    target: &str,
    path: &Path,
    mut seeds: Vec<PathBuf>,
    read: impl Fn(&Path) -> Result<(), String>,
) {
    seeds.extend(corpus(target));
    fuzz(target, read_all(&seeds), |input| {
        std::fs::write(path, input).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        read(path)
    });
}

#[test]
fn task_files() {
    // The task file beside a copy of the bundled objects, as in assets/.
    let dir = tempfile::tempdir().unwrap();
    let (tasks, objects) = (dir.path().join("tasks"), dir.path().join("objects"));
    std::fs::create_dir_all(&tasks).unwrap();
    std::fs::create_dir_all(&objects).unwrap();
    for object in bundled("objects", ".toml") {
        std::fs::copy(&object, objects.join(object.file_name().unwrap())).unwrap();
    }
    let path = tasks.join("task.toml");
    fuzz_file("task", &path, bundled("tasks", ".toml"), |path| {
        if let Ok(task) = no_panic("Task::from_file", || Task::from_file(path))? {
            for name in ["dynamics", "rigid-grid"] {
                no_panic("strategy_params", || task.spec.strategy_params(name))?;
            }
        }
        Ok(())
    });
}

#[test]
fn object_files() {
    let dir = tempfile::tempdir().unwrap();
    // An object may name particle files beside it.
    for file in corpus("npy") {
        std::fs::copy(&file, dir.path().join(file.file_name().unwrap())).unwrap();
    }
    let path = dir.path().join("object.toml");
    fuzz_file("object", &path, bundled("objects", ".toml"), |path| {
        if let Ok(spec) = no_panic("ObjectSpec::from_file", || ObjectSpec::from_file(path))? {
            no_panic("ObjectSpec::build", || spec.build().map(drop))?.ok();
        }
        Ok(())
    });
}

#[test]
fn npy_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("array.npy");
    fuzz_file("npy", &path, Vec::new(), |path| {
        no_panic("read_particles", || read_particles(path).map(drop))?.ok();
        no_panic("read_springs", || read_springs(path).map(drop))?.ok();
        no_panic("read_stiffness", || read_stiffness(path).map(drop))?.ok();
        no_panic("read_trajectory", || read_trajectory(path).map(drop))?.ok();
        no_panic("npy::read_f32", || {
            deformgen::io::npy::read_f32(path, &[4, 3]).map(drop)
        })?
        .ok();
        Ok(())
    });
}

#[test]
fn ply_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("particles.ply");
    fuzz_file("ply", &path, Vec::new(), |path| {
        no_panic("read_particles", || read_particles(path).map(drop))?.ok();
        Ok(())
    });
}

#[test]
fn demonstration_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("demo.json");
    fuzz_file("demo", &path, bundled("demos", ".json"), |path| {
        no_panic("Demo::from_file", || Demo::from_file(path).map(drop))?.ok();
        Ok(())
    });
}

#[test]
fn keyframe_files() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("script.keyframes.toml");
    fuzz_file(
        "keyframes",
        &path,
        bundled("demos", ".keyframes.toml"),
        |path| {
            if let Ok(script) = no_panic("Script::from_file", || Script::from_file(path))? {
                no_panic("Script::commands", || script.commands().map(drop))?.ok();
            }
            Ok(())
        },
    );
}

#[test]
fn control_requests_and_replies() {
    let dir = tempfile::tempdir().unwrap();
    let root = JobsRoot::new(dir.path()).unwrap();
    fuzz("control", read_all(&corpus("control")), |input| {
        let request = no_panic("ControlRequest", || {
            serde_json::from_slice::<ControlRequest>(input)
        })?;
        if let Ok(ControlRequest::Run(Job::Perturb { out, .. })) = request {
            no_panic("JobsRoot::check", || root.check(Path::new(&out)).map(drop))?.ok();
        }
        no_panic("ControlReply", || {
            serde_json::from_slice::<ControlReply>(input).map(drop)
        })?
        .ok();
        Ok(())
    });
}

#[test]
fn openpi_replies() {
    fuzz("openpi", read_all(&corpus("openpi")), |input| {
        no_panic("read_reply", || read_reply(input).map(drop))?.ok();
        Ok(())
    });
}

/// A policy response as the bytes of its header's fields (little-endian
/// u32 status, horizon, action_dim and message_len, then the message) and
/// its payload of f32 actions.
fn response(bytes: &[u8]) -> (PolicyResponseHeader, Vec<f32>) {
    let word = |k: usize| {
        let mut b = [0u8; 4];
        for (i, v) in b.iter_mut().enumerate() {
            *v = bytes.get(4 * k + i).copied().unwrap_or(0);
        }
        u32::from_le_bytes(b)
    };
    let mut header = PolicyResponseHeader {
        status: word(0),
        horizon: word(1),
        action_dim: word(2),
        message_len: word(3),
        message: [0; MESSAGE_BYTES],
    };
    let message = bytes.get(16..).unwrap_or_default();
    let used = message.len().min(MESSAGE_BYTES);
    header.message[..used].copy_from_slice(&message[..used]);
    let payload = bytes
        .get(16 + MESSAGE_BYTES..)
        .unwrap_or_default()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect();
    (header, payload)
}

#[test]
fn policy_responses() {
    fuzz("response", read_all(&corpus("response")), |input| {
        let (header, payload) = response(input);
        no_panic("read_response", || {
            read_response(&header, &payload).map(drop)
        })?
        .ok();
        Ok(())
    });
}

/// The rope's first particles, few enough for every warp.
fn small_rope() -> Vec<[f32; 3]> {
    let task = Task::from_file(&assets().join("tasks/rope.toml")).unwrap();
    task.body
        .rest()
        .iter()
        .take(200)
        .map(|p| p.to_array())
        .collect()
}

/// A plugin call's result: a typed failure is fine, a panic or a wrong answer is not.
fn judged(plugin: &str, result: Result<(), CallError>) -> Result<(), String> {
    match result {
        Ok(()) | Err(CallError::Failed { .. }) => Ok(()),
        Err(other) => Err(format!("{plugin}: {other}")),
    }
}

#[test]
fn strategy_parameters() {
    let rest = small_rope();
    let folder = common::strategy_plugins();
    let scratch = tempfile::tempdir().unwrap();
    for strategy in common::STRATEGIES {
        let plugin = Plugin::load(
            &resolve(strategy, folder),
            PluginKind::Perturb,
            scratch.path(),
        )
        .unwrap();
        let mut seeds: Vec<Vec<u8>> = TASKS
            .iter()
            .map(|t| {
                let task = Task::from_file(&assets().join(format!("tasks/{t}.toml"))).unwrap();
                task.spec.strategy_params(strategy).into_bytes()
            })
            .collect();
        seeds.extend(read_all(&corpus("strategy-params")));
        fuzz(&format!("params-{strategy}"), seeds, |input| {
            let params = String::from_utf8_lossy(input);
            let mut out = rest.clone();
            let call = PerturbInput {
                positions: &rest,
                rest: &rest,
                params: &params,
                seed: 7,
                index: 3,
                grasp: rest[0],
                table_height: 0.0,
            };
            judged(strategy, plugin.perturb(&call, &mut out).map(drop))
        });
    }
}

#[test]
fn warp_parameters() {
    let source = small_rope();
    let target: Vec<[f32; 3]> = source.iter().map(|p| [p[0] + 0.02, p[1], p[2]]).collect();
    let trajectory: Vec<[f32; 8]> = (0..30)
        .map(|f| [0.4 + 0.001 * f as f32, 0.0, 0.2, 1.0, 0.0, 0.0, 0.0, 0.0])
        .collect();
    let folder = common::warp_plugins();
    let scratch = tempfile::tempdir().unwrap();
    for method in common::METHODS {
        let plugin =
            Plugin::load(&resolve(method, folder), PluginKind::Warp, scratch.path()).unwrap();
        let mut seeds: Vec<Vec<u8>> = Vec::new();
        for preset in [Preset::Default, Preset::Released] {
            let named = Method {
                preset,
                options: serde_json::Map::new(),
            };
            for (k, decay) in [
                (None, Decay::None),
                (Some(5), Decay::Linear),
                (Some(10), Decay::Exponential { rate: 0.02 }),
            ] {
                seeds.push(named.params(k, decay, RotationMode::Yaw).into_bytes());
            }
        }
        fuzz(&format!("params-{method}"), seeds, |input| {
            let params = String::from_utf8_lossy(input);
            let mut out = trajectory.clone();
            let call = WarpInput {
                source: &source,
                target: &target,
                trajectory: &trajectory,
                params: &params,
            };
            judged(method, plugin.warp(&call, &mut out))
        });
    }
}
