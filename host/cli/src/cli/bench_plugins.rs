//! `deformgen bench plugins`: per-call p50 and p99 of plugins in process,
//! served by `deformgen plugin-host`, and served from Python, for a warp
//! and a perturbation of the benchmark sheet; and what publishing one
//! frame of the cloth on the particle stream costs (its one copy).

use clap::Args;
use deformgen_ipc_schemas::plugin::abi::PluginKind;
use std::process::Command;

use deformgen_ipc_schemas::services::particles::ParticleFrameHeader;
use deformgen_ipc_schemas::services::service_name;
use std::path::Path;
use std::time::Instant;

use super::plugin_options::PluginOptions;
use super::print_result;
use super::spawned::spawn_ready;
use crate::bench::ipc::percentile;
use crate::bench::plugins::{CALL_TIMEOUT, PluginCalls, Workload};
use crate::error::chain;
use crate::ipc::particle_stream::ParticleStream;
use crate::ipc::plugin_client::plugin_service;
use crate::plugin::{Plugin, default_dir};
use crate::task::spec::Task;

/// Options of `bench plugins`.
#[derive(Debug, Args)]
pub struct PluginBenchArgs {
    /// Particles of the sheet.
    #[arg(long, default_value_t = 5000)]
    particles: usize,
    /// Frames of the warped trajectory.
    #[arg(long, default_value_t = 300)]
    frames: usize,
    /// Timed calls per plugin and path.
    #[arg(long, default_value_t = 300)]
    calls: usize,
    /// Untimed calls first.
    #[arg(long, default_value_t = 30)]
    warmup: usize,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<std::path::PathBuf>,
    /// The Python with the `deformgen_policy` package (default: $DEFORMGEN_PYTHON or python3).
    #[arg(long, env = "DEFORMGEN_PYTHON", default_value = "python3")]
    python: String,
    /// Leave out the Python servers.
    #[arg(long)]
    no_python: bool,
    /// Print one JSON object per row instead of a table.
    #[arg(long)]
    json: bool,
}

/// The particle stream's cost per frame: `calls` publishes of the cloth's
/// state (its copy from the simulator's order into the loaned sample).
fn stream_row(assets: &Path, run: &str, args: &PluginBenchArgs) -> Result<PluginCalls, String> {
    let task = Task::from_file(&super::task_path(assets, "cloth")).map_err(|e| chain(&e))?;
    let state = task.body.rest_state();
    let node = crate::ipc::node("deformgen-bench").map_err(|e| chain(&e))?;
    let stream = ParticleStream::create(&node, &service_name(run, "particles"), task.body.len())
        .map_err(|e| chain(&e))?;
    let mut samples = Vec::with_capacity(args.calls);
    for frame in 0..args.warmup + args.calls {
        let header = ParticleFrameHeader {
            job: 0,
            frame: frame as u64,
            sim_time: 0.0,
            particle_count: 0,
        };
        let started = Instant::now();
        stream
            .publish(header, &task.body, &state)
            .map_err(|e| chain(&e))?;
        if frame >= args.warmup {
            samples.push(started.elapsed());
        }
    }
    Ok(PluginCalls {
        kind: "stream".into(),
        plugin: "particles".into(),
        path: "publish".into(),
        particles: task.body.len(),
        frames: 1,
        calls: args.calls,
        p50_us: percentile(&mut samples, 0.5),
        p99_us: percentile(&mut samples, 0.99),
    })
}

/// Runs `bench plugins`.
pub fn run(assets: &Path, args: &PluginBenchArgs) -> Result<(), String> {
    let run = format!("bench-{}", std::process::id());
    let workload = Workload::new(args.particles, args.frames);
    let libraries = PluginOptions::libraries(args.plugins.as_deref());
    let dir = args.plugins.clone().unwrap_or_else(default_dir);
    let exe = std::env::current_exe().map_err(|e| chain(&e))?;
    if !args.json {
        println!(
            "{:<8} {:<14} {:<12} {:>9} {:>6} {:>10} {:>10}",
            "kind", "plugin", "path", "particles", "frames", "p50 us", "p99 us"
        );
    }
    let report = |row: PluginCalls| {
        print_result(args.json, &row, || {
            format!(
                "{:<8} {:<14} {:<12} {:>9} {:>6} {:>10.1} {:>10.1}",
                row.kind, row.plugin, row.path, row.particles, row.frames, row.p50_us, row.p99_us
            )
        })
    };
    report(stream_row(assets, &run, args)?)?;
    let connect = |name: &str| {
        Plugin::connect(&plugin_service(&run, name), CALL_TIMEOUT).map_err(|e| chain(&e))
    };
    for (library, kind) in [
        ("identity", PluginKind::Warp),
        ("local-rigid", PluginKind::Warp),
        ("particle-noise", PluginKind::Perturb),
    ] {
        let in_process = libraries.open(library, kind, "plugin")?.for_next_job().0;
        report(workload.time(&in_process, "in-process", args.calls, args.warmup)?)?;
        let mut command = Command::new(&exe);
        command
            .args([
                "plugin-host",
                library,
                "--as",
                library,
                "--run",
                &run,
                "--plugins",
            ])
            .arg(&dir);
        let _served = spawn_ready(command, "serving", "deformgen plugin-host")?;
        report(workload.time(&connect(library)?, "plugin-host", args.calls, args.warmup)?)?;
    }
    if args.no_python {
        return Ok(());
    }
    let python_servers: [(&str, &[&str]); 3] = [
        ("echo-warp", &["-m", "deformgen_policy.plugin_echo", "warp"]),
        ("numpy-lr", &["-m", "deformgen_policy.numpy_warp"]),
        (
            "echo-perturb",
            &["-m", "deformgen_policy.plugin_echo", "perturb"],
        ),
    ];
    for (name, words) in python_servers {
        let mut command = Command::new(&args.python);
        command.args(words).args(["--as", name, "--run", &run]);
        let _served = spawn_ready(
            command,
            "serving",
            &format!(
                "{} {} (install plugins/policy-python, or pass --no-python)",
                args.python,
                words.join(" ")
            ),
        )?;
        report(workload.time(&connect(name)?, "python", args.calls, args.warmup)?)?;
    }
    Ok(())
}
