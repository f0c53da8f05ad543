//! `deformgen bench ...`.

use crate::error::chain;
use crate::pipeline::preset::Preset;
use crate::pipeline::reference_check::CheckSpec;
use clap::{Args, Subcommand, ValueEnum};
use std::path::Path;

use super::perturb::load_source;
use super::plugin_options::PluginOptions;
use super::print_result;
use crate::bench::{perturb, physics, warp};
use crate::sim::integrator::IntegratorKind;
use crate::sim::object::ObjectSpec;
use crate::sim::simd::SimdLevel;
use crate::sim::simulator::SimulatorConfig;
use deformgen_ipc_schemas::plugin::abi::PluginKind;

/// What to benchmark.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Simulated frames per second of the push scene, per object, integrator and thread count.
    Physics(PhysicsArgs),
    /// States per minute of a perturbation strategy, per task.
    Perturb(PerturbBenchArgs),
    /// Microseconds per trajectory of each warp method, for K = 5 and K = N.
    Warp(WarpBenchArgs),
    /// Successful demonstrations per hour of `generate`, end to end, per task.
    Generate(GenerateBenchArgs),
    /// Policy round trips (p50, p99) over iceoryx2 and the websocket, and closed-loop frames/s.
    Ipc(super::bench_ipc::IpcBenchArgs),
    /// Per-call p50 and p99 of plugins in process, served by `plugin-host`, and from Python.
    Plugins(super::bench_plugins::PluginBenchArgs),
    /// Images per second of the Gaussian splatting renderer, with each stage's median time.
    Render(super::bench_render::RenderBenchArgs),
}

/// Options of `bench generate`.
#[derive(Debug, Args)]
pub struct GenerateBenchArgs {
    /// Task; all three when absent.
    #[arg(long)]
    task: Option<ObjectName>,
    /// States per task.
    #[arg(long, default_value_t = 6)]
    states: u64,
    /// Parallel workers.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Image size WIDTHxHEIGHT (default: the cameras', 848x480).
    #[arg(long)]
    size: Option<String>,
    /// `both` or `none` (state, action and keypoints only: nothing rendered or encoded).
    #[arg(long, value_parser = super::named_choice::named::<crate::render::Cameras>(), default_value = "both")]
    cameras: crate::render::Cameras,
    /// `splat` or `flat` (default: the task's, `splat` where it names splats).
    #[arg(long, value_parser = super::named_choice::named::<crate::render::RendererKind>())]
    renderer: Option<crate::render::RendererKind>,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<std::path::PathBuf>,
    /// Synthesis presets, each run in turn (default: `default` and `released`).
    #[arg(long, value_parser = super::named_choice::preset())]
    preset: Vec<Preset>,
    /// Integrators, each run in turn on the same seeded states (default: the task's).
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    integrator: Vec<IntegratorKind>,
    /// Check each run whose integrator is not this one against it (`generate --check`).
    #[arg(long)]
    check: Option<CheckSpec>,
    /// Keep the runs in DIR/<task>-<preset>-<integrator> (a rerun resumes them) instead of a temporary folder.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// Print one JSON object per task instead of a table row.
    #[arg(long)]
    json: bool,
}

/// Options of `bench warp`.
#[derive(Debug, Args)]
pub struct WarpBenchArgs {
    /// Particles of the constructed state.
    #[arg(long, default_value_t = 5000)]
    particles: usize,
    /// Frames of the trajectory.
    #[arg(long, default_value_t = 480)]
    frames: usize,
    /// Timed warps per method; the median is reported.
    #[arg(long, default_value_t = 15)]
    repeats: usize,
    /// Methods (default: field, local-rigid, tps, identity).
    #[arg(long = "method")]
    methods: Vec<String>,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<std::path::PathBuf>,
    /// Print one JSON object per run instead of a table row.
    #[arg(long)]
    json: bool,
}

/// Options of `bench perturb`.
#[derive(Debug, Args)]
pub struct PerturbBenchArgs {
    /// Task; all three when absent.
    #[arg(long)]
    task: Option<ObjectName>,
    /// The strategy plugin.
    #[arg(long, default_value = "dynamics")]
    strategy: String,
    /// States per task.
    #[arg(long, default_value_t = 6)]
    count: u64,
    /// Parallel workers.
    #[arg(long, default_value_t = 2)]
    workers: usize,
    /// Folder of plugin libraries (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<std::path::PathBuf>,
    /// Print one JSON object per task instead of a table row.
    #[arg(long)]
    json: bool,
}

/// The bundled objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ObjectName {
    /// The routing rope (~2k particles).
    Rope,
    /// The stuffed toy (~4k particles).
    Toy,
    /// The cloth (4761 particles, ~70k springs, self-collision).
    Cloth,
}

impl ObjectName {
    /// `task`, or all three when `None`.
    fn selected(task: Option<ObjectName>) -> Vec<ObjectName> {
        task.map_or(
            vec![ObjectName::Rope, ObjectName::Toy, ObjectName::Cloth],
            |t| vec![t],
        )
    }

    fn name(self) -> &'static str {
        match self {
            ObjectName::Rope => "rope",
            ObjectName::Toy => "toy",
            ObjectName::Cloth => "cloth",
        }
    }

    fn file(self) -> &'static str {
        match self {
            ObjectName::Rope => "rope.toml",
            ObjectName::Toy => "toy.toml",
            ObjectName::Cloth => "cloth.toml",
        }
    }
}

/// Options of `bench physics`.
#[derive(Debug, Args)]
pub struct PhysicsArgs {
    /// Object to simulate; all three when absent.
    #[arg(long = "task")]
    task: Option<ObjectName>,
    /// Integrator; both when absent.
    #[arg(long, value_parser = super::named_choice::named::<IntegratorKind>())]
    integrator: Option<IntegratorKind>,
    /// Worker threads; 1 and 2 when absent.
    #[arg(long)]
    threads: Option<usize>,
    /// Timed frames (default: 5 for phystwin, 60 for xpbd).
    #[arg(long)]
    frames: Option<usize>,
    /// Untimed frames first.
    #[arg(long, default_value_t = 2)]
    warmup: usize,
    /// Sub-steps per frame (default: the integrator's).
    #[arg(long)]
    substeps: Option<usize>,
    /// SIMD level of the kernels: sse2, avx2, avx512, neon, or `all` (every
    /// level this CPU has, side by side); default: `DEFORMGEN_SIMD`, else
    /// the widest this CPU has.
    #[arg(long, value_parser = parse_simd_choice)]
    simd: Option<SimdChoice>,
    /// Print one JSON object per run instead of a table row.
    #[arg(long)]
    json: bool,
    /// Also hold each integrator but `phystwin` to it on the bundled task's
    /// hang, lift (where the object allows it), drop and push scenes, and
    /// print the worst measure (about a minute per task for the reference).
    #[arg(long)]
    fidelity: bool,
    /// The scenes of `--fidelity` (repeat or comma-separate; default: every
    /// one of hang, lift, drop and push the object allows).
    #[arg(long, value_parser = super::named_choice::named::<crate::fidelity::SceneKind>(), value_delimiter = ',', requires = "fidelity")]
    fidelity_scene: Vec<crate::fidelity::SceneKind>,
}

/// The SIMD levels `bench physics` runs at.
#[derive(Clone, Debug)]
enum SimdChoice {
    /// Every level this CPU has.
    All,
    /// One level.
    One(SimdLevel),
}

/// Parses `--simd`: a level this CPU has, or `all`.
fn parse_simd_choice(text: &str) -> Result<SimdChoice, String> {
    if text == "all" {
        return Ok(SimdChoice::All);
    }
    SimdLevel::parse(text)
        .map(SimdChoice::One)
        .map_err(|e| e.to_string().replace("DEFORMGEN_SIMD=", "--simd "))
}

impl SimdChoice {
    /// The levels chosen; `None` for the simulator's own choice.
    fn levels(choice: Option<&SimdChoice>) -> Vec<Option<SimdLevel>> {
        match choice {
            None => vec![None],
            Some(SimdChoice::One(level)) => vec![Some(*level)],
            Some(SimdChoice::All) => SimdLevel::available().into_iter().map(Some).collect(),
        }
    }
}

/// The worst fidelity measure of one integrator on one task.
#[derive(serde::Serialize)]
struct FidelityRow {
    task: String,
    integrator: IntegratorKind,
    substeps: usize,
    threads: usize,
    worst_scene: crate::fidelity::SceneKind,
    worst_measure: String,
    gap: f64,
    bound: crate::fidelity::Bound,
    all_within: bool,
}

/// The names of `scenes`, comma-separated.
fn scene_names(scenes: &[crate::fidelity::SceneKind]) -> String {
    let names: Vec<&str> = scenes.iter().map(|s| s.name()).collect();
    names.join(", ")
}

/// Task `task` and the object-only scenes of `asked` it allows (all it
/// allows when `asked` is empty); an error when none is left or one
/// needs more than the object.
fn fidelity_scenes(
    assets: &Path,
    task: &str,
    asked: &[crate::fidelity::SceneKind],
) -> Result<(crate::task::spec::Task, Vec<crate::fidelity::SceneKind>), String> {
    use crate::fidelity::{SceneKind, allowed_scenes};
    if let Some(other) = asked.iter().find(|s| !SceneKind::OBJECT_ONLY.contains(s)) {
        return Err(format!(
            "--fidelity-scene {}: the benchmark holds the object alone ({}); `deformgen fidelity --scene {}` runs it",
            other.name(),
            scene_names(&SceneKind::OBJECT_ONLY),
            other.name()
        ));
    }
    let task = crate::task::spec::Task::from_file(&super::task_path(assets, task))
        .map_err(|e| chain(&e))?;
    let asked = if asked.is_empty() {
        &SceneKind::OBJECT_ONLY[..]
    } else {
        asked
    };
    let scenes = allowed_scenes(&task.body, asked);
    if scenes.is_empty() {
        return Err(format!(
            "--fidelity-scene: {} allows none of the scenes asked ({}); it allows {}",
            task.spec.name,
            scene_names(asked),
            scene_names(&allowed_scenes(&task.body, &SceneKind::OBJECT_ONLY))
        ));
    }
    Ok((task, scenes))
}

/// Holds `config` to `phystwin` on `task`'s `scenes` (from
/// [`fidelity_scenes`]) and prints the worst measure.
fn fidelity_row(
    task: &crate::task::spec::Task,
    scenes: &[crate::fidelity::SceneKind],
    config: SimulatorConfig,
    json: bool,
) -> Result<(), String> {
    use crate::fidelity::{FidelityConfig, run};
    let report = run(&FidelityConfig {
        task,
        candidate: config,
        reference: SimulatorConfig::new(IntegratorKind::Phystwin, config.threads),
        scenes: scenes.to_vec(),
        demo: None,
        plugin: None,
        seeds: 0,
    })
    .map_err(|e| chain(&e))?;
    let Some((scene, measure)) = report.worst() else {
        return Ok(());
    };
    let row = FidelityRow {
        task: report.task.clone(),
        integrator: report.candidate,
        substeps: report.candidate_substeps,
        threads: config.threads,
        worst_scene: scene,
        worst_measure: measure.name.clone(),
        gap: measure.gap,
        bound: measure.bound,
        all_within: report.all_within,
    };
    print_result(json, &row, || {
        format!(
            "{:<6} {:<9} fidelity against phystwin, worst: {} {} gap {:.4} ({:?}); every measure within: {}",
            row.task,
            row.integrator.name(),
            row.worst_scene.name(),
            row.worst_measure,
            row.gap,
            row.bound,
            row.all_within
        )
    })
}

/// Runs a benchmark command.
pub fn run(assets: &Path, command: BenchCommand) -> Result<(), String> {
    match command {
        BenchCommand::Physics(args) => physics_bench(assets, &args),
        BenchCommand::Perturb(args) => perturb_bench(assets, &args),
        BenchCommand::Warp(args) => warp_bench(&args),
        BenchCommand::Generate(args) => generate_bench(assets, &args),
        BenchCommand::Ipc(args) => super::bench_ipc::run(assets, &args),
        BenchCommand::Plugins(args) => super::bench_plugins::run(assets, &args),
        BenchCommand::Render(args) => super::bench_render::run(assets, &args),
    }
}

fn physics_bench(assets: &Path, args: &PhysicsArgs) -> Result<(), String> {
    let objects = ObjectName::selected(args.task);
    let integrators = args
        .integrator
        .map_or(vec![IntegratorKind::Xpbd, IntegratorKind::Phystwin], |i| {
            vec![i]
        });
    let threads = args.threads.map_or(vec![1, 2], |t| vec![t]);
    // Each object's task and scenes for the fidelity rows, loaded once and
    // refused before any row is printed.
    let fidelity = objects
        .iter()
        .map(|object| {
            args.fidelity
                .then(|| fidelity_scenes(assets, object.name(), &args.fidelity_scene))
                .transpose()
        })
        .collect::<Result<Vec<_>, _>>()?;
    if !args.json {
        println!(
            "{:<6} {:<9} {:<6} {:>7} {:>9} {:>8} {:>8} {:>10} {:>12}",
            "task",
            "integr.",
            "simd",
            "threads",
            "particles",
            "springs",
            "substeps",
            "frames/s",
            "ns/spring/ss"
        );
    }
    for (object, fidelity) in objects.into_iter().zip(&fidelity) {
        let spec = ObjectSpec::from_file(&assets.join("objects").join(object.file()))
            .map_err(|e| chain(&e))?;
        for &integrator in &integrators {
            for (simd, &t) in SimdChoice::levels(args.simd.as_ref())
                .into_iter()
                .flat_map(|simd| threads.iter().map(move |t| (simd, t)))
            {
                let config = SimulatorConfig {
                    integrator,
                    substeps: args.substeps,
                    threads: t,
                    simd,
                };
                let frames = args.frames.unwrap_or(match integrator {
                    IntegratorKind::Phystwin | IntegratorKind::PhystwinDouble => 5,
                    IntegratorKind::Xpbd | IntegratorKind::Pd => 60,
                });
                let result =
                    physics::run(&spec, config, args.warmup, frames).map_err(|e| chain(&e))?;
                print_result(args.json, &result, || {
                    format!(
                        "{:<6} {:<9} {:<6} {:>7} {:>9} {:>8} {:>8} {:>10.1} {:>12.2}",
                        result.task,
                        result.integrator.name(),
                        result.simd.name(),
                        result.threads,
                        result.particles,
                        result.springs,
                        result.substeps,
                        result.frames_per_s,
                        result.ns_per_spring_substep
                    )
                })?;
            }
            if let Some((task, scenes)) = fidelity
                && integrator != IntegratorKind::Phystwin
            {
                let config = SimulatorConfig {
                    integrator,
                    substeps: args.substeps,
                    threads: threads.iter().copied().max().unwrap_or(1),
                    simd: None,
                };
                fidelity_row(task, scenes, config, args.json)?;
            }
        }
    }
    Ok(())
}

fn perturb_bench(assets: &Path, args: &PerturbBenchArgs) -> Result<(), String> {
    let tasks = ObjectName::selected(args.task);
    let plugin = PluginOptions::libraries(args.plugins.as_deref()).open(
        &args.strategy,
        PluginKind::Perturb,
        "strategy",
    )?;
    let name = plugin.for_next_job().0.name().to_string();
    if !args.json {
        println!(
            "{:<6} {:<16} {:>7} {:>6} {:>9} {:>12}",
            "task", "strategy", "workers", "states", "seconds", "states/min"
        );
    }
    for task in tasks {
        let (source, simulator) =
            load_source(assets, task.name(), None, None, &name, toml::Table::new())?;
        let result = perturb::bench(
            &source,
            &plugin,
            &args.strategy,
            args.count,
            args.workers,
            simulator,
        )?;
        print_result(args.json, &result, || {
            format!(
                "{:<6} {:<16} {:>7} {:>6} {:>9.1} {:>12.1}",
                result.task,
                result.strategy,
                result.workers,
                result.states,
                result.seconds,
                result.states_per_minute
            )
        })?;
    }
    Ok(())
}

fn warp_bench(args: &WarpBenchArgs) -> Result<(), String> {
    let methods = if args.methods.is_empty() {
        ["field", "local-rigid", "tps", "identity"]
            .map(String::from)
            .to_vec()
    } else {
        args.methods.clone()
    };
    if !args.json {
        println!(
            "{:<12} {:>5} {:>9} {:>6} {:>12}",
            "method", "K", "particles", "frames", "median us"
        );
    }
    for name in &methods {
        let plugin = PluginOptions::libraries(args.plugins.as_deref()).warp_once(name)?;
        for k in [Some(5), None] {
            let result = warp::bench(&plugin, k, args.particles, args.frames, args.repeats)?;
            print_result(args.json, &result, || {
                format!(
                    "{:<12} {:>5} {:>9} {:>6} {:>12.0}",
                    result.method, result.k, result.particles, result.frames, result.median_us
                )
            })?;
        }
    }
    Ok(())
}

/// `generate` as the command line would run it, from its words.
#[derive(clap::Parser)]
struct GenerateWords {
    #[command(flatten)]
    args: super::generate::GenerateArgs,
}

fn generate_bench(assets: &Path, args: &GenerateBenchArgs) -> Result<(), String> {
    if !args.json {
        println!(
            "task   preset    integrator  states  successes  demos/hour  physics  render  encode  write  agrees  success by rule"
        );
    }
    let presets = match args.preset.is_empty() {
        true => vec![Preset::Default, Preset::Released],
        false => args.preset.clone(),
    };
    for task in ObjectName::selected(args.task) {
        let integrators = match args.integrator.is_empty() {
            true => {
                let path = super::task_path(assets, task.name());
                let spec = crate::task::spec::Task::from_file(&path).map_err(|e| chain(&e))?;
                vec![spec.spec.integrator]
            }
            false => args.integrator.clone(),
        };
        for preset in &presets {
            for integrator in &integrators {
                let scratch = tempfile::tempdir().map_err(|e| chain(&e))?;
                let name = format!("{}-{}-{integrator}", task.name(), preset.name());
                let out = match &args.out {
                    Some(dir) => dir.join(name),
                    None => scratch.path().join("run"),
                };
                let run = GenerateBenchRun {
                    task,
                    preset: *preset,
                    integrator: *integrator,
                    check: args.check.filter(|c| c.integrator != *integrator),
                };
                generate_bench_row(assets, args, &run, &out)?;
            }
        }
    }
    Ok(())
}

/// What one `bench generate` row runs.
struct GenerateBenchRun {
    task: ObjectName,
    preset: Preset,
    integrator: IntegratorKind,
    /// The reference check, for every integrator but the reference.
    check: Option<CheckSpec>,
}

/// One `generate` run into `out`, and its row.
fn generate_bench_row(
    assets: &Path,
    args: &GenerateBenchArgs,
    run: &GenerateBenchRun,
    out: &Path,
) -> Result<(), String> {
    let (task, preset) = (run.task, run.preset);
    use clap::Parser as _;
    let states = args.states.to_string();
    let workers = args.workers.to_string();
    let mut words = vec![
        "generate",
        "--task",
        task.name(),
        "--preset",
        preset.name(),
        "--states",
        &states,
        "--train",
        &states,
        "--test",
        "0",
        "--workers",
        &workers,
        "--quiet",
        "--out",
    ];
    let out_text = out.display().to_string();
    words.push(&out_text);
    if let Some(size) = &args.size {
        words.extend(["--size", size]);
    }
    if args.cameras == crate::render::Cameras::None {
        words.extend(["--cameras", "none"]);
    }
    if let Some(renderer) = args.renderer {
        words.extend(["--renderer", crate::names::Named::name(renderer)]);
    }
    let plugins = args.plugins.as_ref().map(|p| p.display().to_string());
    if let Some(p) = &plugins {
        words.extend(["--plugins", p]);
    }
    words.extend(["--integrator", run.integrator.name()]);
    let check = run.check.map(|c| c.to_string());
    if let Some(c) = &check {
        words.extend(["--check", c]);
    }
    let parsed = GenerateWords::try_parse_from(words).map_err(|e| chain(&e))?;
    super::generate::execute(assets, &parsed.args, false)?;
    let text = std::fs::read_to_string(out.join("stats.json")).map_err(|e| chain(&e))?;
    let stats: serde_json::Value = serde_json::from_str(&text).map_err(|e| chain(&e))?;
    let wall: f64 = ["perturb", "warp", "episodes", "assemble"]
        .iter()
        .map(|k| stats["stage_wall_time_s"][k].as_f64().unwrap_or(0.0))
        .sum();
    let successes = stats["successes"].as_u64().unwrap_or(0);
    let parts = ["physics_s", "render_s", "encode_s", "write_s"]
        .map(|k| stats["episode_time_s"][k].as_f64().unwrap_or(0.0));
    let total: f64 = parts.iter().sum::<f64>().max(1e-9);
    let per_hour = successes as f64 * 3600.0 / wall.max(1e-9);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "task": task.name(), "preset": preset.name(),
                "integrator": run.integrator.name(), "states": args.states,
                "successes": successes, "wall_s": wall, "demos_per_hour": per_hour,
                "synthesis_success_rate": stats["synthesis_success_rate"],
                "success_by_rule": stats["success_by_rule"],
                "stage_wall_time_s": stats["stage_wall_time_s"],
                "episode_time_s": stats["episode_time_s"],
                "reference_check": stats["reference_check"],
            })
        );
    } else {
        let by_rule: Vec<String> = stats["success_by_rule"]
            .as_object()
            .map(|rules| {
                rules
                    .iter()
                    .map(|(rule, rate)| {
                        format!("{rule} {:.0}%", 100.0 * rate.as_f64().unwrap_or(0.0))
                    })
                    .collect()
            })
            .unwrap_or_default();
        let check = &stats["reference_check"];
        let agrees = match check["verdict_agreement"].as_f64() {
            Some(rate) => format!("{:.0}% of {}", 100.0 * rate, check["episodes"]),
            None => "-".into(),
        };
        println!(
            "{:<6} {:<9} {:<10} {:>7}  {:>9}  {:>10.0}  {:>6.0}%  {:>5.0}%  {:>5.0}%  {:>4.0}%  {:>6}  {}",
            task.name(),
            preset.name(),
            run.integrator.name(),
            args.states,
            successes,
            per_hour,
            100.0 * parts[0] / total,
            100.0 * parts[1] / total,
            100.0 * parts[2] / total,
            100.0 * parts[3] / total,
            agrees,
            by_rule.join(", "),
        );
    }
    Ok(())
}
