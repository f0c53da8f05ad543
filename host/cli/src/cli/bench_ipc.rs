//! `deformgen bench ipc`: policy round trips to Rust and Python echo
//! servers over iceoryx2 and the OpenPI websocket, and closed-loop
//! evaluation frames per second.

use crate::error::chain;
use clap::Args;
use std::net::TcpListener;
use std::path::Path;
use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::print_result;
use super::spawned::{Spawned, spawn_ready};
use super::{load_task_and_demo, parse_size};
use crate::bench::iox2_echo::serve_echo;
use crate::bench::ipc::{RoundTrips, measure, observation};
use crate::bench::openpi_echo::serve_openpi_echo;
use crate::eval::openpi::OpenPiPolicy;
use crate::eval::states::{SOURCE, load_states};
use crate::eval::{EvalConfig, PolicyAddress, evaluate};
use crate::ipc::policy_client::Iox2Policy;
use crate::policy::PolicyClient;
use crate::render::{RenderOptions, Renderer, RendererKind};
use crate::sim::simulator::SimulatorConfig;

/// Options of `bench ipc`.
#[derive(Debug, Args)]
pub struct IpcBenchArgs {
    /// Timed round trips per peer and transport.
    #[arg(long, default_value_t = 2000)]
    count: usize,
    /// Untimed round trips first.
    #[arg(long, default_value_t = 200)]
    warmup: usize,
    /// Image size WIDTHxHEIGHT of both cameras.
    #[arg(long, default_value = "848x480", value_parser = parse_size)]
    size: (usize, usize),
    /// Actions per answer.
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// The Python with the `deformgen_policy` package (default: $DEFORMGEN_PYTHON or python3).
    #[arg(long, env = "DEFORMGEN_PYTHON", default_value = "python3")]
    python: String,
    /// Leave out the Python servers.
    #[arg(long)]
    no_python: bool,
    /// Frames of each closed-loop episode (0 leaves the evaluation out).
    #[arg(long, default_value_t = 240)]
    eval_frames: usize,
    /// Parallel closed-loop episodes.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Print one JSON object per row instead of a table.
    #[arg(long)]
    json: bool,
}

/// Starts `python -m deformgen_policy.echo ARGS` and waits for its first
/// line ("echoing on ADDRESS"); gives the server and the address.
fn python_echo(python: &str, args: &[String]) -> Result<(Spawned, String), String> {
    let mut command = Command::new(python);
    command.args(["-m", "deformgen_policy.echo"]).args(args);
    spawn_ready(
        command,
        "echoing on ",
        &format!(
            "{python} -m deformgen_policy.echo (install it with `pip install plugins/policy-python`, or pass --no-python)"
        ),
    )
}

/// Runs `bench ipc`.
pub fn run(assets: &Path, args: &IpcBenchArgs) -> Result<(), String> {
    let (w, h) = args.size;
    let header = observation(args.size);
    let timeout = Duration::from_secs(10);
    if !args.json {
        println!(
            "full observation: two {w}x{h} RGB images, the state and {} keypoints; answer: {} actions",
            header.keypoint_count, args.horizon
        );
        println!(
            "{:<7} {:<10} {:>7} {:>10} {:>10}",
            "peer", "transport", "count", "p50 us", "p99 us"
        );
    }
    let report = |peer: &str, transport: &str, client: &mut dyn PolicyClient| {
        let (p50_us, p99_us) =
            measure(client, &header, args.count, args.warmup).map_err(|e| chain(&e))?;
        let row = RoundTrips {
            peer: peer.into(),
            transport: transport.into(),
            count: args.count,
            p50_us,
            p99_us,
        };
        print_result(args.json, &row, || {
            format!(
                "{:<7} {:<10} {:>7} {:>10.1} {:>10.1}",
                peer, transport, row.count, p50_us, p99_us
            )
        })
    };
    let run_name = format!("bench-{}", std::process::id());
    // Rust over iceoryx2.
    let stop = Arc::new(AtomicBool::new(false));
    let rust_service = format!("deformgen/{run_name}/rust-policy");
    let (up, is_up) = std::sync::mpsc::channel();
    let echo = {
        let (service, stop, horizon) = (rust_service.clone(), stop.clone(), args.horizon);
        std::thread::spawn(move || {
            serve_echo(&service, horizon, &stop, || {
                let _ = up.send(());
            })
        })
    };
    is_up
        .recv()
        .map_err(|_| "the Rust echo server did not start")?;
    report(
        "rust",
        "iceoryx2",
        &mut Iox2Policy::connect(&rust_service, header.payload_bytes(), timeout)
            .map_err(|e| chain(&e))?,
    )?;
    // Rust over the websocket.
    let listener = TcpListener::bind("127.0.0.1:0").map_err(|e| chain(&e))?;
    let url = format!("ws://{}", listener.local_addr().map_err(|e| chain(&e))?);
    {
        let horizon = args.horizon;
        let stop = stop.clone();
        std::thread::spawn(move || serve_openpi_echo(listener, horizon, stop));
    }
    report(
        "rust",
        "websocket",
        &mut OpenPiPolicy::connect(&url, timeout).map_err(|e| chain(&e))?,
    )?;
    if !args.no_python {
        let service = format!("deformgen/{run_name}/python-policy");
        let horizon = args.horizon.to_string();
        let (_server, _) = python_echo(
            &args.python,
            &[
                "--service".into(),
                service.clone(),
                "--horizon".into(),
                horizon.clone(),
            ],
        )?;
        report(
            "python",
            "iceoryx2",
            &mut Iox2Policy::connect(&service, header.payload_bytes(), timeout)
                .map_err(|e| chain(&e))?,
        )?;
        // Port 0: the server takes a free port and prints its address.
        let (_ws, url) = python_echo(
            &args.python,
            &["--ws-port".into(), "0".into(), "--horizon".into(), horizon],
        )?;
        report(
            "python",
            "websocket",
            &mut OpenPiPolicy::connect(&url, timeout).map_err(|e| chain(&e))?,
        )?;
    }
    if args.eval_frames > 0 {
        closed_loop(assets, args, &rust_service)?;
    }
    stop.store(true, Ordering::Relaxed);
    let _ = echo.join();
    Ok(())
}

/// Closed-loop frames per second of rope episodes against the Rust echo server.
fn closed_loop(assets: &Path, args: &IpcBenchArgs, service: &str) -> Result<(), String> {
    let (task, _, demo_file) = load_task_and_demo(assets, "rope", None)?;
    let states = load_states(&task, SOURCE, &demo_file).map_err(|e| chain(&e))?;
    let renderer = Renderer::new(
        &task,
        RenderOptions {
            size: Some(args.size),
            depth: false,
            // The figures of benches/README.md were measured so.
            kind: RendererKind::Flat,
        },
    )
    .map_err(|e| chain(&e))?;
    let out = tempfile::tempdir().map_err(|e| chain(&e))?;
    for replan in [1, args.horizon] {
        let config = EvalConfig {
            shard: crate::pipeline::perturb_run::Shard::ALL,
            policy: PolicyAddress::Iox2(service.into()),
            episodes: args.workers as u64,
            out: out.path().join(format!("replan-{replan}")),
            replan,
            max_frames: args.eval_frames,
            protocol: crate::eval::Protocol::Default,
            record: false,
            timeout: Duration::from_secs(10),
            workers: args.workers,
            fail_fast: true,
            simulator: SimulatorConfig::new(task.spec.integrator, 1),
            images: crate::eval::images::ObservationImages::Rendered,
        };
        let summary =
            evaluate(&task, Some(&renderer), &states, &config, |_| {}).map_err(|e| chain(&e))?;
        let row = serde_json::json!({
            "closed_loop": "rope",
            "replan": replan,
            "workers": args.workers,
            "frames": summary.frames,
            "frames_per_second": summary.frames_per_second,
        });
        print_result(args.json, &row, || {
            format!(
                "closed loop, rope, {}x{}, replan {replan}, {} workers: {:.1} frames/s ({} frames)",
                args.size.0, args.size.1, args.workers, summary.frames_per_second, summary.frames
            )
        })?;
    }
    Ok(())
}
