//! `deformgen experiment`: generate, train, evaluate and tabulate the
//! paper's comparison; `deformgen experiment eval`: one external policy
//! as a row of an experiment's table.

use crate::error::chain;
use clap::{Args, Subcommand};
use std::path::{Path, PathBuf};

use super::eval::check_images;
use super::{default_threads, parse_size, task_path};
use crate::eval::images::ObservationImages;
use crate::experiment::commands::StageCameras;
use crate::experiment::method::MethodSpec;
use crate::experiment::plan::Seeds;
use crate::experiment::stage::Runner;
use crate::experiment::table::{TABLE_MD, Table};
use crate::experiment::{
    ExperimentSettings, ExternalPolicy, Run, evaluate_external, experiment_root, experiment_steps,
    run_experiment,
};
use crate::pipeline::reference_check::CheckSpec;
use crate::render::Cameras;
use crate::train::PolicyKind;
use crate::train::process::prepare_for_tensors;

/// Options of `experiment`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct ExperimentArgs {
    #[command(subcommand)]
    command: Option<ExperimentCommand>,
    #[command(flatten)]
    run: RunArgs,
}

/// `experiment` subcommands.
#[derive(Debug, Subcommand)]
enum ExperimentCommand {
    /// Evaluate an external policy on a suite of an experiment and add it to its table.
    Eval(ExternalArgs),
}

/// Options of an experiment run.
#[derive(Debug, Args)]
struct RunArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long, required = true)]
    task: Option<String>,
    /// Methods, comma-separated, in the table's order: src, smg-star, dg-star, dg, each optionally @PRESET (dg@released).
    #[arg(long, value_delimiter = ',', default_value = "src,smg-star,dg-star,dg")]
    methods: Vec<MethodSpec>,
    /// Training demonstrations asked of each method.
    #[arg(long, default_value_t = 200)]
    train: usize,
    /// States asked of the DG suite (held-out dynamics states).
    #[arg(long, default_value_t = 100)]
    test: usize,
    /// States asked of the SMG* suite (default: half of --test).
    #[arg(long)]
    test_others: Option<usize>,
    /// States perturbed per demonstration asked at first; a short yield is
    /// topped up (`--max-states-per-demo`), so 1 wastes no episode on a
    /// task whose synthesis rarely fails.
    #[arg(long, default_value_t = 1.0)]
    states_per_demo: f64,
    /// States perturbed at most per demonstration asked: a data run whose
    /// yield leaves it short makes more, up to this many.
    #[arg(long, default_value_t = crate::experiment::DEFAULT_MAX_STATES_PER_DEMO)]
    max_states_per_demo: f64,
    /// The policy trained for every method.
    #[arg(long, value_parser = super::named_choice::named::<PolicyKind>(), default_value = "keypoints")]
    policy: PolicyKind,
    /// Optimiser steps of each policy.
    #[arg(long, default_value_t = 3000)]
    steps: usize,
    /// Samples per step.
    #[arg(long, default_value_t = 64)]
    batch: usize,
    /// Seed of the weights and batches.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Training threads (default: all cores; the weights depend on them).
    #[arg(long)]
    threads: Option<usize>,
    /// Frames between the served policies' new chunks (default 50: the
    /// whole chunk the experiment trains; at 10 the keypoints policies
    /// stalled at the grasp's pause, benches/README.md).
    #[arg(long, default_value_t = 50)]
    replan: usize,
    /// The image policy's evaluation images: `rendered`, or `video` (through
    /// the datasets' H.264 encoder and decoder, as its training frames were).
    #[arg(long, value_parser = super::named_choice::named::<ObservationImages>(), default_value = "rendered")]
    images: ObservationImages,
    /// DG's data-scale policies: demonstration counts, comma-separated, each a row trained on the first K of DG's.
    #[arg(long, value_delimiter = ',')]
    scale: Vec<usize>,
    /// Further training seeds, comma-separated: every policy trained and evaluated once more with each (rows `LABEL seed S`), and a table section with each seed's successes and their mean.
    #[arg(long, value_delimiter = ',')]
    more_seeds: Vec<u64>,
    /// Check every method's data against a reference integrator, as
    /// `generate --check INTEGRATOR[:FRACTION]` does; the table gives each
    /// method's verdict agreement and distances.
    #[arg(long)]
    check: Option<CheckSpec>,
    /// Parallel jobs in generation and evaluation (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
    /// The experiment folder.
    #[arg(long, required = true)]
    out: Option<PathBuf>,
    /// Folder of plugin libraries the generation stages load (default: the one holding this executable).
    #[arg(long, env = "DEFORMGEN_PLUGINS")]
    plugins: Option<PathBuf>,
    /// Print the stages, each with the stages it needs done first, as JSON lines, and run nothing.
    #[arg(long, conflicts_with_all = ["only", "table"])]
    stages: bool,
    /// Write and print the table of the stages done so far, and run nothing.
    #[arg(long, conflicts_with = "only")]
    table: bool,
    /// Run this one stage (those it needs must be done) and no other; write no table.
    #[arg(long)]
    only: Option<String>,
}

/// Options of `experiment eval`.
#[derive(Debug, Args)]
struct ExternalArgs {
    /// A suite of an experiment: EXPERIMENT/suites/dg-test, smg-test or hard.
    #[arg(long)]
    suite: PathBuf,
    /// The policy: `iox2:SERVICE` or `ws://HOST:PORT`.
    #[arg(long)]
    policy: String,
    /// The row's label in the table.
    #[arg(long = "as")]
    label: String,
    /// Actions executed from each answer before the next observation.
    #[arg(long, default_value_t = 10)]
    replan: usize,
    /// `both` (front and wrist images) or `none` (state and keypoints only).
    #[arg(long, value_parser = super::named_choice::named::<Cameras>(), default_value = "both")]
    cameras: Cameras,
    /// Image size WIDTHxHEIGHT (default: the cameras').
    #[arg(long, value_parser = parse_size)]
    size: Option<(usize, usize)>,
    /// `rendered`, or `video` (each camera's frames through the datasets'
    /// H.264 encoder and decoder, as a policy trained on the videos saw them).
    #[arg(long, value_parser = super::named_choice::named::<ObservationImages>(), default_value = "rendered")]
    images: ObservationImages,
    /// Parallel episodes (default: all cores).
    #[arg(long)]
    workers: Option<usize>,
}

/// The running binary, which every stage runs.
fn this_binary() -> Result<PathBuf, String> {
    std::env::current_exe().map_err(|e| format!("cannot find the deformgen binary: {e}"))
}

fn print_table(table: &Table, root: &Path) {
    println!("{}", crate::experiment::report::markdown(table));
    println!("table in {}", root.join(TABLE_MD).display());
}

/// Runs `experiment`.
pub fn run(assets: &Path, args: &ExperimentArgs) -> Result<(), String> {
    // The process's own tensor work is serving checkpoints to its
    // evaluation stages, one observation at a time, beside their workers.
    prepare_for_tensors(1);
    if let Some(ExperimentCommand::Eval(external)) = &args.command {
        return run_external(assets, external);
    }
    let run = &args.run;
    let (Some(task_name), Some(out)) = (&run.task, &run.out) else {
        return Err("experiment needs --task and --out".into());
    };
    if run.workers == Some(0) {
        return Err("--workers must be at least 1".into());
    }
    let task =
        crate::task::spec::Task::from_file(&task_path(assets, task_name)).map_err(|e| chain(&e))?;
    let (settings, seeds) = settings_of(run, task_name, &task);
    let runner = Runner {
        exe: this_binary()?,
        assets: std::path::absolute(assets).unwrap_or_else(|_| assets.into()),
        root: std::path::absolute(out).unwrap_or_else(|_| out.clone()),
        plugins: run
            .plugins
            .as_ref()
            .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.clone())),
    };
    if run.stages {
        let steps = experiment_steps(&settings, seeds, &runner.root).map_err(|e| chain(&e))?;
        for step in steps {
            println!(
                "{}",
                serde_json::to_string(&step.line()).map_err(|e| e.to_string())?
            );
        }
        return Ok(());
    }
    let workers = run.workers.unwrap_or_else(default_threads);
    let which = match (&run.only, run.table) {
        (Some(stage), _) => Run::Only(stage.clone()),
        (None, true) => Run::Table,
        (None, false) => Run::All,
    };
    let mut started = 0;
    let table = run_experiment(&runner, &settings, seeds, workers, &which, |line| {
        started += 1;
        println!("{line}");
    })
    .map_err(|e| chain(&e))?;
    if started == 0 && which == Run::All {
        println!("every stage is done already");
    }
    if let Some(table) = table {
        print_table(&table, &runner.root);
    }
    Ok(())
}

/// The settings and seeds of an experiment run of `task` (named `task_name`).
fn settings_of(
    run: &RunArgs,
    task_name: &str,
    task: &crate::task::spec::Task,
) -> (ExperimentSettings, Seeds) {
    let settings = ExperimentSettings {
        task: task_name.to_string(),
        methods: run.methods.clone(),
        train: run.train,
        test: run.test,
        test_others: run.test_others.unwrap_or(run.test / 2),
        states_per_demo: run.states_per_demo,
        max_states_per_demo: run.max_states_per_demo,
        policy: run.policy,
        steps: run.steps,
        batch: run.batch,
        seed: run.seed,
        threads: run.threads.unwrap_or_else(default_threads),
        replan: run.replan,
        scale: run.scale.clone(),
        more_seeds: run.more_seeds.clone(),
        images: run.images,
        check: run.check,
    };
    let seeds = Seeds {
        base: task.spec.augmentation.seed_base,
        stride: task.spec.augmentation.seed_stride,
    };
    (settings, seeds)
}

/// Runs `experiment eval`.
fn run_external(assets: &Path, args: &ExternalArgs) -> Result<(), String> {
    args.cameras.check(args.size)?;
    check_images(args.cameras, args.images)?;
    let external = ExternalPolicy {
        policy: args.policy.clone(),
        label: args.label.clone(),
        replan: args.replan,
        cameras: StageCameras {
            cameras: args.cameras,
            size: args.size,
        },
        images: args.images,
    };
    let assets = std::path::absolute(assets).unwrap_or_else(|_| assets.into());
    let suite = std::path::absolute(&args.suite).unwrap_or_else(|_| args.suite.clone());
    let workers = args.workers.unwrap_or_else(default_threads);
    let table = evaluate_external(
        &this_binary()?,
        &assets,
        &suite,
        &external,
        workers,
        |line| println!("{line}"),
    )
    .map_err(|e| chain(&e))?;
    print_table(&table, &experiment_root(&suite).map_err(|e| chain(&e))?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{BUNDLED_ASSETS, Cli, Command};
    use super::*;
    use crate::experiment::eval_target;
    use crate::experiment::plan::{Plan, eval_args};
    use clap::Parser as _;

    /// Parses `words` as the command line would, naming `stage` if clap refuses them.
    fn parsed(stage: &str, words: &[String]) {
        let line = ["deformgen", "--assets", "/assets"]
            .into_iter()
            .map(String::from)
            .chain(words.iter().cloned());
        if let Err(e) = Cli::try_parse_from(line) {
            panic!("the plan's stage {stage} is not a command line: {e}\n{words:?}");
        }
    }

    /// Every stage an experiment plans, for each policy kind and with every
    /// option that adds arguments, parses as the command it names: a flag
    /// renamed in one command and not in the plan fails here.
    #[test]
    fn every_planned_stage_is_a_command_line_the_binary_takes() {
        for extra in [
            &[
                "--check",
                "phystwin:0.5",
                "--scale",
                "10",
                "--more-seeds",
                "7",
            ][..],
            &[
                "--policy",
                "image",
                "--images",
                "video",
                "--max-states-per-demo",
                "3",
            ],
        ] {
            let words = [
                "deformgen",
                "experiment",
                "--task",
                "rope",
                "--methods",
                "src,smg-star,dg-star,dg,dg@released",
                "--train",
                "20",
                "--test",
                "10",
                "--out",
                "/x",
            ]
            .into_iter()
            .chain(extra.iter().copied());
            let cli = Cli::try_parse_from(words).unwrap();
            let Command::Experiment(args) = cli.command else {
                panic!("not an experiment")
            };
            let task =
                crate::task::spec::Task::from_file(&task_path(Path::new(BUNDLED_ASSETS), "rope"))
                    .unwrap();
            let (settings, seeds) = settings_of(&args.run, "rope", &task);
            let plan = Plan::new(&settings, seeds, Path::new("/x"), 2);
            assert!(plan.data.len() >= 4 && !plan.train.is_empty());
            for stage in plan.data.iter().chain(plan.train.iter().map(|(_, s)| s)) {
                parsed(&stage.stage, &stage.args);
            }
            let target = eval_target(&settings, "iox2:deformgen/x/policy", settings.replan, 2);
            let eval = eval_args("rope", Path::new("/x/suite"), &target, Path::new("/x/eval"));
            parsed("eval", &eval);
        }
    }
}
