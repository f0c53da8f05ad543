//! `deformgen warp`: the task's demonstration transferred to every state of
//! a `perturb` folder (trajectory synthesis in phases), or, in the bare form,
//! one trajectory warped from a source state to a target state with the
//! same parameters on every frame, no phases and no resampling, for checking
//! the mathematics against other implementations.

use crate::error::chain;
use clap::{Args, ValueEnum};
use deformgen_ipc_schemas::plugin::author::WarpInput;
use std::path::{Path, PathBuf};

use super::plugin_options::PluginOptions;
use super::progress_bars::StageBars;
use super::read_points;
use crate::io::npy::write_f32;
use crate::pipeline::preset::Preset;
use crate::pipeline::progress::Progress;
use crate::pipeline::synthesis::Method;
use crate::sim::particle_file::read_trajectory;
use crate::task::spec::{Decay, RotationMode};
use deformgen_warp_math::Query;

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
    /// Preset: `default`, `paper`, `yawonly` or `released` (see `pipeline::preset`).
    #[arg(long, value_parser = super::named_choice::preset())]
    preset: Option<Preset>,
    /// Bare: where the warp queries each pose (field, local-rigid): the tool centre point or the flange.
    #[arg(long, value_parser = super::named_choice::query())]
    query: Option<Query>,
    /// Bare: phases, only `none` (required there).
    #[arg(long, value_enum)]
    phases: Option<Phases>,
    #[command(flatten)]
    plugins: PluginOptions,
    /// Synthesis: a folder for `traj_NNNNNN.npy` and `index.jsonl`; bare: the warped trajectory's `.npy`.
    #[arg(long)]
    out: PathBuf,
    /// A hook for tests (synthesis): before state N is begun (before its
    /// plugin is asked for), say so on standard error and wait until
    /// standard input closes, so that a swap or a kill lands exactly there.
    #[arg(long, hide = true)]
    hold_before_state: Option<u64>,
}

/// The decay option as the plugins read it.
fn decay(text: &str) -> Result<Decay, String> {
    match text {
        "none" => Ok(Decay::None),
        "linear" => Ok(Decay::Linear),
        _ => {
            let rate = text
                .strip_prefix("exp:")
                .and_then(|r| r.parse::<f64>().ok())
                .filter(|r| r.is_finite() && *r >= 0.0)
                .ok_or_else(|| {
                    format!("--decay {text}: write none, linear or exp:RATE with RATE >= 0")
                })?;
            Ok(Decay::Exponential { rate })
        }
    }
}

/// The plugin parameters the options give: the call's `k`, decay, rotation
/// and preset, and the method options `--jacobian` and `--query`.
fn params(args: &WarpArgs) -> Result<String, String> {
    let rotation = match &args.rotation {
        None => RotationMode::default(),
        Some(text) => serde_json::from_value(text.as_str().into())
            .map_err(|_| format!("--rotation {text}: write full, yaw or none"))?,
    };
    let mut method = Method {
        preset: args.preset.unwrap_or_default(),
        options: serde_json::Map::new(),
    };
    if let Some(jacobian) = &args.jacobian {
        method
            .options
            .insert("jacobian".into(), jacobian.as_str().into());
    }
    if let Some(query) = args.query {
        let name = serde_json::to_value(query).map_err(|e| e.to_string())?;
        method.options.insert("query".into(), name);
    }
    let decay = args.decay.as_deref().map_or(Ok(Decay::None), decay)?;
    Ok(method.params(args.k, decay, rotation))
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

/// Synthesises a trajectory for every written state of `states`.
fn synthesise_all(assets: &Path, task: &str, states: &Path, args: &WarpArgs) -> Result<(), String> {
    use crate::pipeline::warp_run::{WarpJob, warp_states};
    let (task, demo, demo_file) = super::load_task_and_demo(assets, task, args.demo.as_deref())?;
    let followed = args.plugins.warp(&args.method)?;
    let plugin = followed.listed();
    let method = Method::new(
        plugin.name(),
        args.preset.unwrap_or_default(),
        &task.spec.warping,
    );
    let job = WarpJob {
        plugin: &followed,
        method: &method,
        label: &args.method,
        warping: &task.spec.warping,
        demo: &demo.commands,
        demo_file: &demo_file,
        settle: None,
        workers: 1,
        keep_written: false,
    };
    let bars = StageBars::new(true);
    let progress =
        |event: Progress| super::render_holding(&bars, event, args.hold_before_state, "warp");
    let lines = warp_states(&job, states, &args.out, &progress).map_err(|e| chain(&e))?;
    let failed = lines.iter().filter(|l| l.error.is_some()).count();
    println!(
        "synthesised {} trajectories with {} {} into {}; failed: {failed} (retried by a rerun)",
        lines.len() - failed,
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
        read_trajectory(&required(&args.trajectory, "trajectory")?).map_err(|e| chain(&e))?;
    let params = params(args)?;
    let plugin = args.plugins.warp_once(&args.method)?;
    let mut out = trajectory.clone();
    let input = WarpInput {
        source: &source,
        target: &target,
        trajectory: &trajectory,
        params: &params,
    };
    plugin.warp(&input, &mut out).map_err(|e| chain(&e))?;
    let flat: Vec<f32> = out.iter().flatten().copied().collect();
    write_f32(&args.out, &[out.len() as u64, 8], &flat).map_err(|e| chain(&e))?;
    println!(
        "warped {} frames with {} {} ({params}) into {}",
        out.len(),
        plugin.name(),
        plugin.version(),
        args.out.display()
    );
    Ok(())
}
