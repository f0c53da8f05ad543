//! `deformgen fidelity`: one integrator against another (by default the
//! task's against `phystwin`) on the scenes of [`crate::fidelity`], each
//! measure printed beside its bound, or as JSON.

use crate::error::chain;
use clap::Args;
use std::path::{Path, PathBuf};

use super::default_threads;
use super::plugin_options::PluginOptions;
use crate::fidelity::{Bound, FidelityConfig, FidelityReport, SceneKind, run};
use crate::sim::integrator::IntegratorKind;
use crate::sim::simulator::SimulatorConfig;
use deformgen_ipc_schemas::plugin::abi::PluginKind;

/// Options of `fidelity`.
#[derive(Debug, Args)]
pub struct FidelityArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long)]
    task: String,
    /// Scenes to run (repeat or comma-separate); the default runs every
    /// scene the object allows (`lift` only for objects the fingers open around).
    #[arg(long, value_parser = super::named_choice::named::<SceneKind>(), value_delimiter = ',')]
    scene: Vec<SceneKind>,
    /// The integrator under test (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    candidate: Option<IntegratorKind>,
    /// Its sub-steps per frame (default: the integrator's).
    #[arg(long)]
    substeps: Option<usize>,
    /// The integrator it is held to.
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>(), default_value = "phystwin")]
    reference: IntegratorKind,
    /// Worker threads of both.
    #[arg(long)]
    threads: Option<usize>,
    /// States made in the `perturb` scene.
    #[arg(long, default_value_t = 10)]
    seeds: u64,
    /// Demonstration file for `demo` and `perturb` (default: `<assets>/demos/<task>.json`).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Folder of plugin libraries, for `perturb` (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `fidelity`.
pub fn run_command(assets: &Path, args: &FidelityArgs) -> Result<(), String> {
    if args.substeps == Some(0) {
        return Err("--substeps must be at least 1".into());
    }
    let (task, demo, demo_file) =
        super::load_task_and_demo(assets, &args.task, args.demo.as_deref())?;
    // Held to itself on purpose (`--candidate` given), an integrator shows
    // its determinism; by default, the reference held to itself shows nothing.
    let integrator = args.candidate.unwrap_or(task.spec.integrator);
    if args.candidate.is_none() && integrator == args.reference && args.substeps.is_none() {
        return Err(format!(
            "the task's integrator is {integrator}, the reference already: give --candidate xpbd or pd, or --substeps to compare sub-step counts"
        ));
    }
    // Every scene the object allows, or those asked for, each once, in the order given.
    let scenes = if args.scene.is_empty() {
        crate::fidelity::allowed_scenes(&task.body, &SceneKind::ALL)
    } else {
        let mut unique: Vec<SceneKind> = Vec::new();
        for s in &args.scene {
            if !unique.contains(s) {
                unique.push(*s);
            }
        }
        unique
    };
    let plugin = if scenes.contains(&SceneKind::Perturb) {
        Some(PluginOptions::libraries(args.plugins.as_deref()).open(
            "dynamics",
            PluginKind::Perturb,
            "strategy",
        )?)
    } else {
        None
    };
    let current = plugin.as_ref().map(|p| p.for_next_job().0);
    let threads = args.threads.unwrap_or_else(default_threads);
    let candidate = SimulatorConfig {
        substeps: args.substeps,
        ..SimulatorConfig::new(integrator, threads)
    };
    let config = FidelityConfig {
        task: &task,
        candidate,
        reference: SimulatorConfig::new(args.reference, threads),
        scenes,
        demo: Some((&demo, demo_file)),
        plugin: current.as_deref(),
        seeds: args.seeds,
    };
    let report = run(&config).map_err(|e| chain(&e))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| chain(&e))?
        );
    } else {
        print_report(&report);
    }
    Ok(())
}

/// The report as a table.
fn print_report(report: &FidelityReport) {
    println!(
        "{} ({} sub-steps) against {} ({} sub-steps) on {}: {} particles, extent {:.3} m",
        report.candidate,
        report.candidate_substeps,
        report.reference,
        report.reference_substeps,
        report.task,
        report.particles,
        report.extent
    );
    println!(
        "{:<8} {:<46} {:>11} {:>11} {:>9} {:>9}  verdict",
        "scene", "measure", report.candidate, report.reference, "gap", "bound"
    );
    for scene in &report.scenes {
        for m in &scene.measures {
            let (gap, bound) = match m.bound {
                Bound::Relative(limit) => (
                    format!("{:.1} %", 100.0 * m.gap),
                    format!("{:.0} %", 100.0 * limit),
                ),
                Bound::OfExtent(limit) => (
                    format!("{:.2} %", 100.0 * m.gap),
                    format!("{:.0} % ext", 100.0 * limit),
                ),
                Bound::Equal => (format!("{}", m.gap), "equal".into()),
            };
            println!(
                "{:<8} {:<46} {:>11.5} {:>11.5} {:>9} {:>9}  {}",
                scene.scene.name(),
                m.name,
                m.candidate,
                m.reference,
                gap,
                bound,
                if m.within { "within" } else { "OUT" }
            );
        }
        if let Some([c, r]) = &scene.strains {
            println!(
                "{:<8} strains (max / p99 / p90 / p50): {} {:.4} / {:.4} / {:.4} / {:.4}; {} {:.4} / {:.4} / {:.4} / {:.4}",
                scene.scene.name(),
                report.candidate,
                c.max,
                c.p99,
                c.p90,
                c.p50,
                report.reference,
                r.max,
                r.p99,
                r.p90,
                r.p50
            );
        }
        println!(
            "{:<8} seconds: {} {:.1}, {} {:.1}",
            scene.scene.name(),
            report.candidate,
            scene.seconds[0],
            report.reference,
            scene.seconds[1]
        );
    }
    println!(
        "every measure within its bound: {}",
        if report.all_within { "yes" } else { "no" }
    );
}
