//! `deformgen warp`: the task's demonstration transferred to every state of
//! a `perturb` folder (trajectory synthesis in phases), or, in the bare form,
//! one trajectory warped from a source state to a target state with the
//! same parameters on every frame, no phases and no resampling, for checking
//! the mathematics against other implementations.

use clap::{Args, ValueEnum};
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::WarpInput;
use std::path::{Path, PathBuf};

use super::read_points;
use crate::io::npy::write_f32;
use crate::plugin::library::Plugin;
use crate::plugin::{default_dir, resolve};
use crate::sim::particle_file::read_trajectory;

/// Phase handling; only `none` (every frame alike) in the bare form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Phases {
    /// Every frame warped with the same parameters, by its index.
    None,
}

/// Options of `warp`.
#[derive(Debug, Args)]
pub struct WarpArgs {
    /// Synthesis: the task (a name in `<assets>/tasks/` or a path).
    #[arg(long, requires = "states", conflicts_with_all = ["source_state", "target_state", "trajectory"])]
    task: Option<String>,
    /// Synthesis: a folder written by `deformgen perturb`.
    #[arg(long)]
    states: Option<PathBuf>,
    /// Synthesis: the demonstration (default: the task's bundled one).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Bare: the state the trajectory was recorded on (N x 3 `.npy` or `.ply`).
    #[arg(long, requires_all = ["target_state", "trajectory", "phases"])]
    source_state: Option<PathBuf>,
    /// Bare: the state to transfer it to (same particles, same order).
    #[arg(long)]
    target_state: Option<PathBuf>,
    /// Bare: the trajectory (T x 8 float32 `.npy`).
    #[arg(long)]
    trajectory: Option<PathBuf>,
    /// Warp plugin: `field`, `local-rigid`, `tps`, `identity`, or a library's path.
    #[arg(long)]
    method: String,
    /// Nearest particles (field: all when absent; local-rigid: 5).
    #[arg(long)]
    k: Option<usize>,
    /// `none`, `linear` or `exp:RATE` over the frame index.
    #[arg(long)]
    decay: Option<String>,
    /// Rotation restriction (field).
    #[arg(long)]
    rotation: Option<String>,
    /// Jacobian (field).
    #[arg(long)]
    jacobian: Option<String>,
    /// Preset (field): `default`, `paper` or `yawonly`.
    #[arg(long)]
    preset: Option<String>,
    /// Bare: phases, only `none` (required there).
    #[arg(long, value_enum)]
    phases: Option<Phases>,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// Synthesis: a folder for `traj_NNNNNN.npy` and `index.jsonl`; bare: the warped trajectory's `.npy`.
    #[arg(long)]
    out: PathBuf,
}

/// The decay option as the plugins read it.
fn decay(text: &str) -> Result<serde_json::Value, String> {
    match text {
        "none" => Ok(serde_json::json!({"kind": "none"})),
        "linear" => Ok(serde_json::json!({"kind": "linear"})),
        _ => {
            let rate = text
                .strip_prefix("exp:")
                .and_then(|r| r.parse::<f64>().ok())
                .filter(|r| r.is_finite() && *r >= 0.0)
                .ok_or_else(|| {
                    format!("--decay {text}: write none, linear or exp:RATE with RATE >= 0")
                })?;
            Ok(serde_json::json!({"kind": "exponential", "rate": rate}))
        }
    }
}

/// The plugin parameters the options give (only those given).
fn params(args: &WarpArgs) -> Result<String, String> {
    let mut map = serde_json::Map::new();
    if let Some(k) = args.k {
        map.insert("k".into(), k.into());
    }
    if let Some(d) = &args.decay {
        map.insert("decay".into(), decay(d)?);
    }
    for (key, value) in [
        ("rotation", &args.rotation),
        ("jacobian", &args.jacobian),
        ("preset", &args.preset),
    ] {
        if let Some(v) = value {
            map.insert(key.into(), v.clone().into());
        }
    }
    Ok(serde_json::Value::Object(map).to_string())
}

/// Loads warp plugin `method` from `plugins` (default the executable's folder) or a path.
pub(super) fn load_warp_plugin(method: &str, plugins: Option<&Path>) -> Result<Plugin, String> {
    let dir = plugins.map_or_else(default_dir, Path::to_path_buf);
    let scratch = std::env::temp_dir();
    Plugin::load(&resolve(method, &dir), PluginKind::Warp, &scratch).map_err(|e| {
        format!("{e} (method `{method}`; build the plugins with `cargo build --release --workspace`, or point --plugins at their folder)")
    })
}

/// Runs `warp` in the form its options ask for.
pub fn run(assets: &Path, args: &WarpArgs) -> Result<(), String> {
    match (&args.task, &args.states, &args.source_state) {
        (Some(task), Some(states), None) => synthesise_all(assets, task, states, args),
        (None, None, Some(_)) => bare(args),
        _ => Err(
            "give --task and --states (synthesis), or --source-state, --target-state, --trajectory and --phases none (bare)"
                .into(),
        ),
    }
}

/// One line of a synthesis folder's `index.jsonl`.
#[derive(serde::Serialize)]
struct TrajectoryEntry<'a> {
    state: u64,
    file: String,
    method: &'a str,
    preset: Option<&'a str>,
    phases: crate::pipeline::synthesis::Phases,
    plugin: crate::pipeline::state_index::PluginId,
    source_state: String,
    target_state: String,
    demo: String,
}

/// `path` made absolute (as given when that fails), for the index.
fn absolute(path: &Path) -> String {
    std::path::absolute(path)
        .unwrap_or_else(|_| path.to_path_buf())
        .display()
        .to_string()
}

/// Synthesises a trajectory for every written state of `states`.
fn synthesise_all(assets: &Path, task: &str, states: &Path, args: &WarpArgs) -> Result<(), String> {
    use crate::pipeline::state_index::{PluginId, SOURCE_FILE, read_written};
    use crate::pipeline::synthesis::{Method, synthesise};
    let task = crate::task::spec::Task::from_file(&super::task_path(assets, task))
        .map_err(|e| e.to_string())?;
    let demo_file = args
        .demo
        .clone()
        .unwrap_or_else(|| super::demo_path(assets, &task.spec.name));
    let demo = crate::episode::demo::Demo::from_file(&demo_file).map_err(|e| e.to_string())?;
    let source = read_points(&states.join(SOURCE_FILE))?;
    let entries = read_written(states).map_err(|e| {
        format!(
            "cannot read {}: {e} (is it a `deformgen perturb` folder?)",
            states.join("index.jsonl").display()
        )
    })?;
    let plugin = load_warp_plugin(&args.method, args.plugins.as_deref())?;
    let method = Method {
        name: plugin.name().to_string(),
        preset: args.preset.clone(),
    };
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    let mut lines = Vec::new();
    for (index, entry) in &entries {
        let file = states.join(entry.file.as_deref().unwrap_or_default());
        let target = read_points(&file)?;
        let made = synthesise(
            &plugin,
            &method,
            &task.spec.warping,
            &source,
            &target,
            &demo.commands,
        )
        .map_err(|e| format!("state {index}: {e}"))?;
        let name = format!("traj_{index:06}.npy");
        let flat: Vec<f32> = made.commands.iter().flatten().copied().collect();
        write_f32(
            &args.out.join(&name),
            &[made.commands.len() as u64, 8],
            &flat,
        )
        .map_err(|e| e.to_string())?;
        let line = TrajectoryEntry {
            state: *index,
            file: name,
            method: &args.method,
            preset: args.preset.as_deref(),
            phases: made.phases,
            plugin: PluginId {
                name: plugin.name().into(),
                version: plugin.version().into(),
            },
            source_state: absolute(&states.join(SOURCE_FILE)),
            target_state: absolute(&file),
            demo: absolute(&demo_file),
        };
        lines.push(serde_json::to_string(&line).map_err(|e| e.to_string())?);
    }
    crate::io::atomic::write_atomically(&args.out.join("index.jsonl"), |w| {
        use std::io::Write as _;
        lines.iter().try_for_each(|l| writeln!(w, "{l}"))
    })
    .map_err(|e| e.to_string())?;
    println!(
        "synthesised {} trajectories with {} {} into {}",
        lines.len(),
        plugin.name(),
        plugin.version(),
        args.out.display()
    );
    Ok(())
}

/// Runs the bare `warp`.
fn bare(args: &WarpArgs) -> Result<(), String> {
    let required = |p: &Option<PathBuf>, name: &str| {
        p.clone()
            .ok_or_else(|| format!("the bare warp needs --{name}"))
    };
    let source = read_points(&required(&args.source_state, "source-state")?)?;
    let target = read_points(&required(&args.target_state, "target-state")?)?;
    let trajectory =
        read_trajectory(&required(&args.trajectory, "trajectory")?).map_err(|e| e.to_string())?;
    let params = params(args)?;
    let plugin = load_warp_plugin(&args.method, args.plugins.as_deref())?;
    let mut out = trajectory.clone();
    let input = WarpInput {
        source: &source,
        target: &target,
        trajectory: &trajectory,
        params: &params,
    };
    plugin.warp(&input, &mut out).map_err(|e| e.to_string())?;
    let flat: Vec<f32> = out.iter().flatten().copied().collect();
    write_f32(&args.out, &[out.len() as u64, 8], &flat).map_err(|e| e.to_string())?;
    println!(
        "warped {} frames with {} {} ({params}) into {}",
        out.len(),
        plugin.name(),
        plugin.version(),
        args.out.display()
    );
    Ok(())
}
