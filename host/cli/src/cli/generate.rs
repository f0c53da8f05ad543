//! `deformgen generate`: from the task's one demonstration to a training
//! and a test dataset (perturb, warp, replay with both cameras, split), and
//! `deformgen merge`: the shards of one run joined into one dataset.

use super::progress_bars::StageBars;
use super::progress_json::print_json_line;
use crate::error::chain;
use crate::experiment::commands::flag;
use crate::pipeline::preset::Preset;
use crate::pipeline::progress::Progress;
use crate::pipeline::reference_check::{CHECK_STAGE, CheckSpec};
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::{default_threads, parse_size, task_path};
use crate::pipeline::assemble::{Assembled, Format, assemble};
use crate::pipeline::generate::{
    CONFIG_FILE, GenerateConfig, GenerateMethod, Inputs, REPLAY_STAGE, assemble_config, generate,
};
use crate::pipeline::perturb::Source;
use crate::pipeline::perturb_run::{Shard, check_count};
use crate::render::{Cameras, RendererKind};
use crate::sim::simulator::SimulatorConfig;
use crate::task::spec::Task;
use deformgen_ipc_schemas::plugin::abi::PluginKind;

/// Options of `generate`.
#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long = flag::TASK)]
    task: String,
    /// The method: dg (DeformGen), dg-star, smg-star, or src (the source demonstration alone).
    #[arg(long = flag::METHOD, value_parser = super::named_choice::named::<GenerateMethod>(), default_value = "dg")]
    method: GenerateMethod,
    /// The method's perturbation plugin replaced: a library's name or path, or `iox2:NAME`.
    #[arg(long)]
    strategy: Option<String>,
    /// The method's warp plugin replaced: a library's name or path, or `iox2:NAME`.
    #[arg(long)]
    warp: Option<String>,
    /// States to perturb (before sharding).
    #[arg(long = flag::STATES, default_value_t = 8)]
    states: u64,
    /// At most this many states in all: while the states made leave the
    /// training and test splits short, more are made, as many as the yield
    /// so far says are needed (default: --states, no more).
    #[arg(long = flag::MAX_STATES)]
    max_states: Option<u64>,
    /// Successful episodes for the training split.
    #[arg(long = flag::TRAIN, default_value_t = 5)]
    train: usize,
    /// Successful episodes for the test split, after the training ones.
    #[arg(long = flag::TEST, default_value_t = 2)]
    test: usize,
    /// Run folder (default: `runs/<task>-<method>`).
    #[arg(long = flag::OUT)]
    out: Option<PathBuf>,
    /// Seed of state 0 (default: the task's `augmentation.seed_base`).
    #[arg(long = flag::SEED)]
    seed: Option<u64>,
    /// Parallel jobs (default: all cores).
    #[arg(long = flag::WORKERS)]
    workers: Option<usize>,
    /// Only states equal to i modulo n; join the shards with `deformgen merge`.
    #[arg(long, default_value = "0/1")]
    shard: Shard,
    /// Dataset formats, comma-separated: lerobot-v3, lerobot-v21, mcap.
    #[arg(long, default_value = "lerobot-v3")]
    format: String,
    /// Image size WIDTHxHEIGHT (default: the cameras', 848x480).
    #[arg(long = flag::SIZE, value_parser = parse_size)]
    size: Option<(usize, usize)>,
    /// `both` (front and wrist videos) or `none` (state, action and keypoints only).
    #[arg(long = flag::CAMERAS, value_parser = super::named_choice::named::<Cameras>(), default_value = "both")]
    cameras: Cameras,
    /// How the images are drawn: `splat` (the task's 3D Gaussian splats,
    /// the default where the task has splat assets) or `flat` (flat-shaded
    /// boxes and balls, the default otherwise).
    #[arg(long = flag::RENDERER, value_parser = super::named_choice::named::<RendererKind>())]
    renderer: Option<RendererKind>,
    /// Synthesis preset: ours (`default`), the paper's text (`paper`), the
    /// released code (`released`), or its warp at the tool centre (`yawonly`).
    #[arg(long = flag::PRESET, value_parser = super::named_choice::preset(), default_value = "default")]
    preset: Preset,
    /// A run folder of the same task, demonstration, integrator, strategy
    /// and seed (DG's for DG*, which the paper gives DG's states): its
    /// perturbed states are copied instead of made again.
    #[arg(long = flag::STATES_FROM)]
    states_from: Option<PathBuf>,
    /// Execute a share of the episodes again with a reference integrator
    /// from the same start state under the same trajectory, and record both
    /// verdicts under every rule and the Chamfer distance every 30th frame
    /// (`reference_check/`, summarised in stats.json): INTEGRATOR[:FRACTION],
    /// say `phystwin` (a tenth) or `phystwin:0.5`; the episodes are chosen by
    /// the run's seed.
    #[arg(long = flag::CHECK)]
    check: Option<CheckSpec>,
    #[command(flatten)]
    source: super::perturb::SourceOptions,
    /// Hide the progress bars.
    #[arg(long = flag::QUIET)]
    quiet: bool,
    /// Print the progress as JSON lines on standard output (for launchers)
    /// instead of drawing bars.
    #[arg(long)]
    progress_json: bool,
    /// A hook for tests: once this many episodes are recorded, say so on
    /// standard error and wait for standard input to close, so that a kill
    /// lands exactly there.
    #[arg(long, hide = true)]
    hold_after_episodes: Option<u64>,
    /// A hook for tests: as `--hold-after-episodes`, once this many
    /// episodes are checked.
    #[arg(long, hide = true)]
    hold_after_checks: Option<u64>,
}

/// Options of `merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Folder the joined datasets and stats.json are written to.
    #[arg(long)]
    out: PathBuf,
    /// The shards' run folders (all of one run, each with a different --shard).
    #[arg(required = true)]
    shards: Vec<PathBuf>,
}

fn print_assembled(out: &Path, assembled: &Assembled) {
    println!(
        "{} of {} episodes succeeded: {} to {}, {} to {}, {} hard samples in {}; figures in {}",
        assembled.successes,
        assembled.episodes,
        assembled.train.len(),
        out.join("train").display(),
        assembled.test.len(),
        out.join("test").display(),
        assembled.hard.len(),
        out.join("hard").display(),
        out.join("stats.json").display(),
    );
}

/// Runs `generate`.
pub fn run(assets: &Path, args: &GenerateArgs) -> Result<(), String> {
    let (out, assembled) = execute(assets, args, true)?;
    match assembled {
        Some(assembled) => print_assembled(&out, &assembled),
        None => println!(
            "shard {}/{} done in {}; join the shards with `deformgen merge --out DIR SHARD...`",
            args.shard.index,
            args.shard.count,
            out.display()
        ),
    }
    Ok(())
}

/// Runs `generate`, announcing it on standard output when `announce`; the
/// run folder and, unless sharded, what was assembled.
pub(super) fn execute(
    assets: &Path,
    args: &GenerateArgs,
    announce: bool,
) -> Result<(PathBuf, Option<Assembled>), String> {
    if args.states == 0 && args.method != GenerateMethod::Src {
        return Err("--states must be at least 1".into());
    }
    if args.workers == Some(0) {
        return Err("--workers must be at least 1".into());
    }
    if args.states_from.is_some() && args.method == GenerateMethod::Src {
        return Err("--states-from: method src perturbs no states to copy".into());
    }
    // Before anything is written; the perturbation run checks it again.
    check_count(args.states).map_err(|e| chain(&e))?;
    let (mut task, demo, demo_file) =
        super::load_task_and_demo(assets, &args.task, args.source.demo.as_deref())?;
    if args.preset == Preset::Released {
        task.success.decide_by_released_rules(false);
    }
    let integrator = args.source.integrator.unwrap_or(task.spec.integrator);
    if let Some(check) = args.check {
        check.against(integrator).map_err(|e| chain(&e))?;
    }
    let method_name = crate::names::Named::name(args.method).to_string();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("runs/{}-{method_name}", task.spec.name)));
    let perturb = match args.method.strategy() {
        Some(strategy) => Some(args.source.plugins.open(
            args.strategy.as_deref().unwrap_or(strategy),
            PluginKind::Perturb,
            "strategy",
        )?),
        None => None,
    };
    let warp = match args.method.warp() {
        Some(method) => Some(
            args.source
                .plugins
                .warp(args.warp.as_deref().unwrap_or(method))?,
        ),
        None => None,
    };
    let source = match &perturb {
        Some(plugin) => {
            let (current, _) = plugin.for_next_job();
            Some(
                Source::from_demo(
                    task.clone(),
                    &demo,
                    &demo_file,
                    args.source.integrator,
                    current.name(),
                    toml::Table::new(),
                )
                .map_err(|e| chain(&e))?,
            )
        }
        None => None,
    };
    let simulator = source.as_ref().map_or_else(
        || SimulatorConfig::new(args.source.integrator.unwrap_or(task.spec.integrator), 1),
        |(_, s)| *s,
    );
    let inputs = Inputs {
        task: &task,
        demo: &demo,
        demo_file: &demo_file,
        perturb: source.as_ref().map(|(s, _)| s).zip(perturb.as_ref()),
        warp: warp.as_ref(),
        simulator,
        states_from: args.states_from.as_deref(),
    };
    let config = GenerateConfig {
        task: task.spec.name.clone(),
        method: args.method,
        preset: args.preset,
        states: if args.method == GenerateMethod::Src {
            1
        } else {
            args.states
        },
        train: args.train,
        test: args.test,
        seed: args.seed,
        shard: (args.shard.index, args.shard.count),
        formats: Format::parse_list(&args.format).map_err(|e| e.to_string())?,
        size: args.size,
        cameras: args.cameras,
        renderer: RendererKind::for_task(args.renderer, &task),
        strategy: args.strategy.clone(),
        warp: args.warp.clone(),
        max_states: args.max_states,
        check: args.check,
    };
    args.cameras.check(args.size)?;
    let workers = args.workers.unwrap_or_else(default_threads);
    if announce {
        println!(
            "generating {} with {method_name}: {} states (shard {}/{}), {} workers, into {}",
            task.spec.name,
            config.states,
            args.shard.index,
            args.shard.count,
            workers,
            out.display()
        );
    }
    let bars = StageBars::new(!args.quiet && !args.progress_json);
    let (recorded, checked) = (AtomicU64::new(0), AtomicU64::new(0));
    let progress = |event: Progress| {
        let hold = match &event {
            Progress::Advanced { stage } if stage == REPLAY_STAGE => {
                Some((&recorded, args.hold_after_episodes, "episodes"))
            }
            Progress::Advanced { stage } if stage == CHECK_STAGE => {
                Some((&checked, args.hold_after_checks, "checks"))
            }
            _ => None,
        };
        if args.progress_json {
            print_json_line(&event);
        } else {
            bars.render(event);
        }
        if let Some((count, hold_at, what)) = hold {
            let done = count.fetch_add(1, Ordering::Relaxed) + 1;
            if hold_at == Some(done) {
                super::hold(&format!("generate: holding after {done} {what}"));
            }
        }
    };
    let assembled = generate(&inputs, &config, &out, workers, &progress).map_err(|e| chain(&e))?;
    Ok((out, assembled))
}

/// Runs `merge`.
pub fn merge(assets: &Path, args: &MergeArgs) -> Result<(), String> {
    let mut configs = Vec::new();
    for shard in &args.shards {
        let path = shard.join(CONFIG_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "cannot read {}: {e} (is it a `deformgen generate` folder?)",
                path.display()
            )
        })?;
        let config: GenerateConfig =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        configs.push(config);
    }
    let first = configs[0].clone();
    let count = first.shard.1;
    let mut seen = vec![false; count as usize];
    for (config, shard) in configs.iter().zip(&args.shards) {
        let same = GenerateConfig {
            shard: first.shard,
            ..config.clone()
        };
        if same != first {
            return Err(format!(
                "{} was made with other settings than {}; only shards of one run can be merged",
                shard.display(),
                args.shards[0].display()
            ));
        }
        if config.shard.1 != count || std::mem::replace(&mut seen[config.shard.0 as usize], true) {
            return Err(format!(
                "{} is shard {}/{}, given twice or from another split of the run",
                shard.display(),
                config.shard.0,
                config.shard.1
            ));
        }
    }
    if let Some(missing) = seen.iter().position(|s| !s) {
        return Err(format!(
            "shard {missing}/{count} is missing; give every shard's folder"
        ));
    }
    let task = Task::from_file(&task_path(assets, &first.task)).map_err(|e| chain(&e))?;
    let merged = GenerateConfig {
        shard: (0, 1),
        ..first
    };
    let assembled = assemble(&args.shards, &args.out, &assemble_config(&task, &merged))
        .map_err(|e| chain(&e))?;
    print_assembled(&args.out, &assembled);
    Ok(())
}
