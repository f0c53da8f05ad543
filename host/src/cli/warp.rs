//! `deformgen warp`, the bare form: one trajectory warped from a source
//! state to a target state by a warp plugin, every frame with the same
//! parameters, no phases and no resampling, for checking the mathematics
//! against other implementations.

use clap::{Args, ValueEnum};
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use deformgen_ipc_schemas::plugin::author::WarpInput;
use std::path::{Path, PathBuf};

use crate::io::npy::write_f32;
use crate::plugin::library::Plugin;
use crate::plugin::{default_dir, resolve};
use crate::sim::particle_file::{read_particles, read_trajectory};

/// Phase handling; only `none` (every frame alike) in the bare form.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Phases {
    /// Every frame warped with the same parameters, by its index.
    None,
}

/// Options of `warp`.
#[derive(Debug, Args)]
pub struct WarpArgs {
    /// The state the trajectory was recorded on (N x 3 `.npy` or `.ply`).
    #[arg(long)]
    source_state: PathBuf,
    /// The state to transfer it to (same particles, same order).
    #[arg(long)]
    target_state: PathBuf,
    /// The trajectory (T x 8 float32 `.npy`).
    #[arg(long)]
    trajectory: PathBuf,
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
    /// Phases: only `none` here.
    #[arg(long, value_enum)]
    phases: Phases,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// Where to write the warped trajectory (T x 8 float32 `.npy`).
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
pub fn load_warp_plugin(method: &str, plugins: Option<&Path>) -> Result<Plugin, String> {
    let dir = plugins.map_or_else(default_dir, Path::to_path_buf);
    let scratch = std::env::temp_dir();
    Plugin::load(&resolve(method, &dir), PluginKind::Warp, &scratch).map_err(|e| {
        format!("{e} (method `{method}`; build the plugins with `cargo build --release --workspace`, or point --plugins at their folder)")
    })
}

/// Runs the bare `warp`.
pub fn run(args: &WarpArgs) -> Result<(), String> {
    let to_arrays = |path: &Path| -> Result<Vec<[f32; 3]>, String> {
        Ok(read_particles(path)
            .map_err(|e| e.to_string())?
            .iter()
            .map(|p| p.to_array())
            .collect())
    };
    let source = to_arrays(&args.source_state)?;
    let target = to_arrays(&args.target_state)?;
    let trajectory = read_trajectory(&args.trajectory).map_err(|e| e.to_string())?;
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
