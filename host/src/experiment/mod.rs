//! `deformgen experiment`: the paper's comparison in one command. Each
//! method's data is generated, one policy per method is trained with the
//! same architecture, steps and seed, and each is evaluated on every test
//! suite under the released protocol; `table.md` and `table.json` gather
//! the success rates with their intervals, the stages' wall times and the
//! paper's figures.
//!
//! Every stage is a `deformgen` command of its own (logged in `logs/`),
//! and `stages.json` records those that finished: a rerun skips them and
//! resumes the one that was cut (generation and training resume
//! themselves; an evaluation cut short is run again). `experiment.json`
//! holds the settings; a rerun may add methods at the end of `--methods`
//! (their stages run, the others' stay done); other settings in the same
//! folder are refused.

pub mod commands;
pub mod distance;
pub mod distance_report;
pub mod ledger;
pub mod method;
pub mod paper;
pub mod plan;
pub mod report;
pub mod seeds;
pub mod served;
pub mod stage;
pub mod steps;
pub mod suites;
pub mod table;

use crate::pipeline::reference_check::CheckSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

use crate::eval::images::ObservationImages;
use crate::io::atomic::write_json;
use crate::train::PolicyKind;
use commands::StageCameras;
use ledger::{Ledger, StageRecord};
use method::MethodSpec;
use plan::{
    EvalTarget, Plan, Seeds, eval_args, eval_folder, eval_stage, policy_folder, policy_rows,
};
use served::ServedPolicy;
use stage::Runner;
use steps::{SUITES_STEP, Step, StepKind, steps};
use suites::{SUITES_DIR, read_suite, write_suite};
use table::Table;

/// The settings file of an experiment.
pub const SETTINGS_FILE: &str = "experiment.json";

/// States perturbed at most per demonstration asked, unless told otherwise:
/// enough for a yield of a fifth.
pub const DEFAULT_MAX_STATES_PER_DEMO: f64 = 5.0;

fn default_max_states_per_demo() -> f64 {
    DEFAULT_MAX_STATES_PER_DEMO
}

/// Everything the results depend on; a rerun must give the same.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSettings {
    /// The task, as `--task` names it.
    pub task: String,
    /// The methods, in the table's order.
    pub methods: Vec<MethodSpec>,
    /// Training demonstrations asked of each method (1 Src has one).
    pub train: usize,
    /// States asked of the DG suite.
    pub test: usize,
    /// States asked of the SMG* suite.
    pub test_others: usize,
    /// States perturbed per demonstration asked.
    pub states_per_demo: f64,
    /// States perturbed at most per demonstration asked, when the yield
    /// leaves a data run short (experiments made before the top-up were
    /// made without one, and are topped up to the default when rerun).
    #[serde(default = "default_max_states_per_demo")]
    pub max_states_per_demo: f64,
    /// The policy trained for every method.
    pub policy: PolicyKind,
    /// Optimiser steps.
    pub steps: usize,
    /// Samples per step.
    pub batch: usize,
    /// Seed of the weights and batches.
    pub seed: u64,
    /// Training threads (the weights depend on them).
    pub threads: usize,
    /// Frames between the served policies' new chunks.
    pub replan: usize,
    /// Demonstration counts of DG's data-scale policies (each trained on
    /// the first K of DG's demonstrations).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scale: Vec<usize>,
    /// Further training seeds: every policy trained and evaluated once
    /// more with each, on the same data, to show what the seed alone moves.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub more_seeds: Vec<u64>,
    /// The image policy's evaluation images: as rendered, or through the
    /// datasets' video codec, as its training frames were (experiments
    /// made before the choice evaluated rendered frames).
    #[serde(default, skip_serializing_if = "ObservationImages::is_rendered")]
    pub images: ObservationImages,
    /// The reference check of every method's data run (`generate --check`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check: Option<CheckSpec>,
}

/// Why an experiment could not run.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// The settings cannot be run.
    #[error("{0}")]
    Settings(String),
    /// The folder holds an experiment with other settings.
    #[error(
        "{path} holds an experiment with other settings ({differences}); use another --out, or its settings to resume it (methods may be added at the end of its --methods, unless the first SMG* would move its SMG* suite)"
    )]
    OtherSettings {
        /// The folder.
        path: PathBuf,
        /// Which settings differ, with both values.
        differences: String,
    },
    /// A table was asked of a folder that holds no experiment.
    #[error(
        "{0} holds no experiment (no {SETTINGS_FILE}): run the experiment first, or give its --out"
    )]
    NoExperiment(PathBuf),
    /// A stage's command failed.
    #[error("stage `{stage}` failed ({status}); its log is {log}:\n{tail}")]
    Stage {
        /// The stage.
        stage: String,
        /// How the command ended.
        status: String,
        /// Its log.
        log: PathBuf,
        /// The log's last lines.
        tail: String,
    },
    /// A stage's command could not be started.
    #[error("stage `{stage}` could not start: {detail}")]
    Spawn {
        /// The stage.
        stage: String,
        /// Why.
        detail: String,
    },
    /// A trained policy could not be served.
    #[error("cannot serve the checkpoint {checkpoint}: {detail}")]
    Policy {
        /// The checkpoint folder.
        checkpoint: PathBuf,
        /// Why.
        detail: String,
    },
    /// A folder given as a suite is not one.
    #[error(
        "{0} is not a suite of an experiment (no suite.json): give EXPERIMENT/suites/dg-test, smg-test or hard"
    )]
    NotASuite(PathBuf),
    /// A suite has no states to evaluate on.
    #[error("suite {0} has no states: its synthesis gave none")]
    EmptySuite(PathBuf),
    /// A row label cannot be used.
    #[error("{0}")]
    Label(String),
    /// `--only` names no step of the experiment.
    #[error("the experiment has no stage `{stage}`; its stages: {known}")]
    UnknownStage {
        /// The name given.
        stage: String,
        /// The experiment's stages.
        known: String,
    },
    /// `--only` names a step whose prerequisites are not done.
    #[error("stage `{stage}` needs {needs} done first")]
    NotReady {
        /// The step.
        stage: String,
        /// The steps it waits for.
        needs: String,
    },
    /// A file could not be read or written.
    #[error("{path}: {detail}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        detail: String,
    },
}

/// A closure that turns an error about `path` into [`ExperimentError::Io`].
pub(crate) fn io_error<E: std::fmt::Display>(
    path: &Path,
) -> impl Fn(E) -> ExperimentError + use<E> {
    let path = path.to_path_buf();
    move |e| ExperimentError::Io {
        path: path.clone(),
        detail: e.to_string(),
    }
}

/// The JSON file at `path`, read into `T`.
pub(crate) fn read_json<T: for<'de> Deserialize<'de>>(path: &Path) -> Result<T, ExperimentError> {
    let text = std::fs::read_to_string(path).map_err(io_error(path))?;
    serde_json::from_str(&text).map_err(io_error(path))
}

impl ExperimentSettings {
    /// Refuses settings that cannot be run.
    pub fn check(&self) -> Result<(), ExperimentError> {
        let refuse = |m: &str| Err(ExperimentError::Settings(m.into()));
        if self.methods.is_empty() {
            return refuse("--methods names no method");
        }
        for (i, m) in self.methods.iter().enumerate() {
            if self.methods[..i].contains(m) {
                return refuse(&format!("--methods names {m} twice"));
            }
        }
        if self.train == 0 || self.steps == 0 || self.batch == 0 || self.threads == 0 {
            return refuse("--train, --steps, --batch and --threads must be at least 1");
        }
        if self.replan == 0 {
            return refuse("--replan must be at least 1");
        }
        if self.images == ObservationImages::Video && self.policy != PolicyKind::Image {
            return refuse(
                "--images video is for --policy image: the keypoints policy is evaluated without cameras",
            );
        }
        if !(self.states_per_demo >= 1.0 && self.states_per_demo.is_finite()) {
            return refuse("--states-per-demo must be a number of at least 1");
        }
        if !(self.max_states_per_demo >= self.states_per_demo
            && self.max_states_per_demo.is_finite())
        {
            return refuse("--max-states-per-demo must be a number of at least --states-per-demo");
        }
        if !self.scale.is_empty() && !self.methods.contains(&plan::DG) {
            return refuse("--scale trains DG on fewer demonstrations: put dg in --methods");
        }
        for (i, &k) in self.scale.iter().enumerate() {
            if k == 0 || k >= self.train || self.scale[..i].contains(&k) {
                return refuse(&format!(
                    "--scale {k}: give distinct counts from 1 to under --train {} (DG's own row has all of them)",
                    self.train
                ));
            }
        }
        for (i, &seed) in self.more_seeds.iter().enumerate() {
            if seed == self.seed || self.more_seeds[..i].contains(&seed) {
                return refuse(&format!(
                    "--more-seeds {seed}: give seeds other than --seed {} and each other",
                    self.seed
                ));
            }
        }
        Ok(())
    }

    /// The settings that differ from `other`, each with both values.
    fn differences(&self, other: &Self) -> String {
        let (a, b) = (serde_json::to_value(self), serde_json::to_value(other));
        let (Ok(serde_json::Value::Object(a)), Ok(serde_json::Value::Object(b))) = (a, b) else {
            return "unreadable".into();
        };
        a.iter()
            .filter(|(k, v)| b.get(*k) != Some(v))
            .map(|(k, v)| {
                let was = b.get(k).map_or("none".into(), |w| w.to_string());
                format!("{k}: {was} there, {v} given")
            })
            .collect::<Vec<_>>()
            .join("; ")
    }
}

/// Writes the settings into `root`, or checks them against those there:
/// the same settings resume the experiment, and settings that only add
/// methods at the end of its list extend it (the file is rewritten); any
/// other settings are refused.
fn claim(root: &Path, settings: &ExperimentSettings, seeds: Seeds) -> Result<(), ExperimentError> {
    let path = root.join(SETTINGS_FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            let existing: ExperimentSettings = serde_json::from_str(&text)
                .map_err(|e| io_error(&path)(format!("not an experiment's settings: {e}")))?;
            if &existing == settings {
                return Ok(());
            }
            if !extends(settings, &existing, seeds, root) {
                return Err(ExperimentError::OtherSettings {
                    path: root.into(),
                    differences: settings.differences(&existing),
                });
            }
            write_json(&path, settings).map_err(io_error(&path))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            std::fs::create_dir_all(root).map_err(io_error(root))?;
            write_json(&path, settings).map_err(io_error(&path))
        }
        Err(e) => Err(io_error(&path)(e)),
    }
}

/// Whether `wider` (settings other than `existing`) is `existing` with
/// methods added at the end of its list and nothing else changed: every
/// stage of `existing` is one of `wider` with the same command, and the suites come from the same runs
/// (adding the first SMG* would move the SMG* suite, so it is not an
/// extension).
fn extends(
    wider: &ExperimentSettings,
    existing: &ExperimentSettings,
    seeds: Seeds,
    root: &Path,
) -> bool {
    let others_equal = ExperimentSettings {
        methods: existing.methods.clone(),
        ..wider.clone()
    } == *existing;
    if !others_equal || !wider.methods.starts_with(&existing.methods) {
        return false;
    }
    let (old, new) = (
        Plan::new(existing, seeds, root, 1),
        Plan::new(wider, seeds, root, 1),
    );
    old.suites == new.suites
        && old.data.iter().all(|stage| new.data.contains(stage))
        && old.train.iter().all(|row| new.train.contains(row))
}

/// How the evaluations of `settings` reach `policy` with `workers`
/// parallel episodes: the cameras of its policy kind, and for the image
/// policy the images it is shown.
pub fn eval_target<'a>(
    settings: &ExperimentSettings,
    policy: &'a str,
    replan: usize,
    workers: usize,
) -> EvalTarget<'a> {
    EvalTarget {
        policy,
        replan,
        workers,
        cameras: StageCameras::of(settings.policy),
        images: settings.images,
    }
}

/// Runs `stage`; says what it does; gives its record for the ledger.
fn run_stage(
    runner: &Runner,
    stage: &plan::CommandStage,
    say: &mut impl FnMut(&str),
) -> Result<StageRecord, ExperimentError> {
    say(&format!(
        "{}: deformgen {}",
        stage.stage,
        stage.args.join(" ")
    ));
    runner.run(&stage.stage, &stage.args)
}

/// Runs evaluation stage `stage` into `root/final_dir`: into a `.partial`
/// folder first (one left by a cut run is removed), renamed when done.
fn run_eval(
    runner: &Runner,
    ledger: &mut Ledger,
    stage: &str,
    final_dir: &Path,
    args: impl FnOnce(&Path) -> Vec<String>,
    say: &mut impl FnMut(&str),
) -> Result<(), ExperimentError> {
    let partial = final_dir.with_extension("partial");
    let io = io_error::<std::io::Error>;
    for dir in [&partial, &final_dir.to_path_buf()] {
        if dir.exists() {
            std::fs::remove_dir_all(dir).map_err(io(dir))?;
        }
    }
    if let Some(parent) = partial.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    let args = args(&partial);
    say(&format!("{stage}: deformgen {}", args.join(" ")));
    let record = runner.run(stage, &args)?;
    std::fs::rename(&partial, final_dir).map_err(io(final_dir))?;
    ledger.finish(record)
}

/// What every step of one experiment run shares.
struct Context<'a> {
    runner: &'a Runner,
    settings: &'a ExperimentSettings,
    plan: Plan,
    workers: usize,
}

impl Context<'_> {
    /// Whether `row`'s data has a demonstration to train on: a data run
    /// without a single success gives no policy to train or evaluate.
    fn trainable(&self, row: &plan::PolicyRow) -> bool {
        table::training(&self.runner.root, &row.method.folder())
            .is_ok_and(|t| t.is_some_and(|t| t.demos > 0))
    }

    /// Runs `step` unless the ledger has it done (or it has nothing to do).
    fn run(
        &self,
        ledger: &mut Ledger,
        step: &Step,
        say: &mut impl FnMut(&str),
    ) -> Result<(), ExperimentError> {
        let root = &self.runner.root;
        if step.done(ledger) {
            return Ok(());
        }
        match &step.kind {
            StepKind::Data(stage) => {
                // A stale data run resumes its folder: its time adds up.
                let earlier_s = ledger.wall_s(&step.name).unwrap_or(0.0);
                let mut record = run_stage(self.runner, stage, say)?;
                record.wall_s += earlier_s;
                ledger.finish(record)
            }
            StepKind::Suites => {
                let started = Instant::now();
                for (suite, from) in &self.plan.suites {
                    write_suite(root, *suite, from)?;
                }
                ledger.finish(StageRecord {
                    stage: SUITES_STEP.into(),
                    command: Vec::new(),
                    wall_s: started.elapsed().as_secs_f64(),
                })
            }
            StepKind::Train(row, stage) => {
                if !self.trainable(row) {
                    return Ok(());
                }
                // Stale: trained on data since topped up, so trained again
                // from the start (a checkpoint of the old data would resume).
                if ledger.has(&step.name) {
                    let policy = root.join(policy_folder(&row.folder));
                    if policy.exists() {
                        std::fs::remove_dir_all(&policy).map_err(io_error(&policy))?;
                    }
                }
                let record = run_stage(self.runner, stage, say)?;
                ledger.finish(record)
            }
            StepKind::Eval(row, suite) => {
                let suite_dir = root.join(SUITES_DIR).join(suite.name());
                let has_states = read_suite(&suite_dir).is_ok_and(|i| i.states > 0);
                if !has_states || !self.trainable(row) {
                    return Ok(());
                }
                let service = format!(
                    "deformgen/experiment-{}/{}-{}",
                    std::process::id(),
                    row.folder,
                    suite.name()
                );
                let _served = ServedPolicy::start(
                    &root.join(policy_folder(&row.folder)),
                    &service,
                    self.settings.replan,
                )?;
                let policy = format!("iox2:{service}");
                let target = eval_target(self.settings, &policy, 1, self.workers);
                let out = root.join(eval_folder(&row.folder, *suite));
                run_eval(
                    self.runner,
                    ledger,
                    &step.name,
                    &out,
                    |partial| eval_args(&self.settings.task, &suite_dir, &target, partial),
                    say,
                )
            }
        }
    }
}

/// Which steps of an experiment to run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Run {
    /// Every step not done, in order, then the table.
    All,
    /// The one step of this name (those it needs must be done), and no table.
    Only(String),
    /// No step: the table of the steps done so far (of a run still going,
    /// or stopped).
    Table,
}

/// Runs the experiment of `settings` in `runner.root` (`seeds`: the
/// task's), skipping what its ledger has; `workers` parallel jobs in
/// generation and evaluation; `say` hears each stage as it starts. Gives
/// the table, also written to `table.md` and `table.json`, when it ran
/// every step or was asked only for the table.
pub fn run_experiment(
    runner: &Runner,
    settings: &ExperimentSettings,
    seeds: Seeds,
    workers: usize,
    which: &Run,
    mut say: impl FnMut(&str),
) -> Result<Option<Table>, ExperimentError> {
    settings.check()?;
    let root = &runner.root;
    if *which == Run::Table && !root.join(SETTINGS_FILE).is_file() {
        return Err(ExperimentError::NoExperiment(root.clone()));
    }
    claim(root, settings, seeds)?;
    let mut ledger = Ledger::open(root)?;
    let context = Context {
        runner,
        settings,
        plan: Plan::new(settings, seeds, root, workers),
        workers,
    };
    let all = steps(&context.plan);
    match which {
        Run::All => {
            for step in &all {
                context.run(&mut ledger, step, &mut say)?;
            }
            let table = Table::gather(root, settings, &ledger)?;
            report::write(&table, root)?;
            Ok(Some(table))
        }
        Run::Table => {
            let table = Table::gather(root, settings, &ledger)?;
            report::write(&table, root)?;
            Ok(Some(table))
        }
        Run::Only(name) => {
            let Some(step) = all.iter().find(|s| &s.name == name) else {
                return Err(ExperimentError::UnknownStage {
                    stage: name.clone(),
                    known: all
                        .iter()
                        .map(|s| s.name.clone())
                        .collect::<Vec<_>>()
                        .join(", "),
                });
            };
            let missing: Vec<&str> = step
                .after
                .iter()
                .filter(|needed| !done(&ledger, &all, needed) && !skipped(&context, &all, needed))
                .map(String::as_str)
                .collect();
            if !missing.is_empty() {
                return Err(ExperimentError::NotReady {
                    stage: name.clone(),
                    needs: missing.join(", "),
                });
            }
            context.run(&mut ledger, step, &mut say)?;
            Ok(None)
        }
    }
}

/// Whether step `name` of `all` is done and not stale.
fn done(ledger: &Ledger, all: &[Step], name: &str) -> bool {
    all.iter()
        .find(|s| s.name == name)
        .is_some_and(|s| s.done(ledger))
}

/// Whether step `name` is one that has nothing to do (a training run
/// whose data has no demonstration), so that none waits for it.
fn skipped(context: &Context, all: &[Step], name: &str) -> bool {
    all.iter()
        .find(|s| s.name == name)
        .is_some_and(|s| matches!(&s.kind, StepKind::Train(row, _) if !context.trainable(row)))
}

/// The steps of the experiment of `settings` in `root`, as `--stages`
/// prints them; the folder is claimed for the settings, or refused when it
/// holds other settings, as a run would.
pub fn experiment_steps(
    settings: &ExperimentSettings,
    seeds: Seeds,
    root: &Path,
) -> Result<Vec<Step>, ExperimentError> {
    settings.check()?;
    claim(root, settings, seeds)?;
    Ok(steps(&Plan::new(settings, seeds, root, 1)))
}

/// An external policy to add to an experiment's table.
#[derive(Clone, Debug)]
pub struct ExternalPolicy {
    /// Its `eval --policy` address.
    pub policy: String,
    /// Its row label.
    pub label: String,
    /// Actions executed from each answer.
    pub replan: usize,
    /// What the cameras render.
    pub cameras: StageCameras,
    /// The images it is shown.
    pub images: ObservationImages,
}

/// The experiment a suite folder `EXPERIMENT/suites/<name>` belongs to.
pub fn experiment_root(suite_dir: &Path) -> Result<PathBuf, ExperimentError> {
    suite_dir
        .parent()
        .and_then(Path::parent)
        .filter(|r| r.join(SETTINGS_FILE).is_file())
        .map(Path::to_path_buf)
        .ok_or_else(|| ExperimentError::NotASuite(suite_dir.into()))
}

/// Evaluates `external` on the suite in `suite_dir` (a folder
/// `EXPERIMENT/suites/<name>`) and rewrites the experiment's table with its
/// row. Does nothing when that evaluation is done already.
pub fn evaluate_external(
    exe: &Path,
    assets: &Path,
    suite_dir: &Path,
    external: &ExternalPolicy,
    workers: usize,
    mut say: impl FnMut(&str),
) -> Result<Table, ExperimentError> {
    let info = read_suite(suite_dir)?;
    let root = experiment_root(suite_dir)?;
    let settings: ExperimentSettings = read_json(&root.join(SETTINGS_FILE))?;
    check_label(&external.label, &settings)?;
    if info.states == 0 {
        return Err(ExperimentError::EmptySuite(suite_dir.into()));
    }
    let runner = Runner {
        exe: exe.into(),
        assets: assets.into(),
        root: root.clone(),
        plugins: None,
    };
    let mut ledger = Ledger::open(&root)?;
    let stage = eval_stage(&external.label, info.suite);
    if !ledger.done(&stage, None, &[SUITES_STEP.into()]) {
        let target = EvalTarget {
            policy: &external.policy,
            replan: external.replan,
            workers,
            cameras: external.cameras,
            images: external.images,
        };
        let out = root.join(eval_folder(&external.label, info.suite));
        run_eval(
            &runner,
            &mut ledger,
            &stage,
            &out,
            |partial| eval_args(&settings.task, suite_dir, &target, partial),
            &mut say,
        )?;
    } else {
        say(&format!("{stage}: done already"));
    }
    let table = Table::gather(&root, &settings, &ledger)?;
    report::write(&table, &root)?;
    Ok(table)
}

/// Refuses a row label that is empty, not a folder name, or a method's.
fn check_label(label: &str, settings: &ExperimentSettings) -> Result<(), ExperimentError> {
    let fit = !label.is_empty()
        && label
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        && !label.starts_with('.');
    if !fit {
        return Err(ExperimentError::Label(format!(
            "--as `{label}`: a label is letters, digits, `-`, `_` and `.`"
        )));
    }
    if policy_rows(settings)
        .iter()
        .any(|r| r.label == label || r.folder == label)
    {
        return Err(ExperimentError::Label(format!(
            "--as `{label}` is one of the experiment's own policies: give the external policy another label"
        )));
    }
    Ok(())
}

/// Settings for unit tests: the rope, `methods` (comma-separated) and
/// `scale`, 200 training demonstrations asked, 100 and 50 test states.
#[cfg(test)]
pub(crate) fn test_settings(methods: &str, scale: Vec<usize>) -> ExperimentSettings {
    ExperimentSettings {
        task: "rope".into(),
        methods: methods.split(',').map(|m| m.parse().unwrap()).collect(),
        train: 200,
        test: 100,
        test_others: 50,
        states_per_demo: 1.5,
        max_states_per_demo: 5.0,
        policy: PolicyKind::Keypoints,
        steps: 10,
        batch: 8,
        seed: 0,
        threads: 1,
        replan: 10,
        scale,
        more_seeds: Vec::new(),
        images: ObservationImages::Rendered,
        check: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEEDS: Seeds = Seeds {
        base: 1600,
        stride: 1,
    };

    /// Claims a fresh folder for `first`, then gives what claiming it for
    /// `then` says and the settings file after it.
    fn claim_twice(first: &str, then: &str) -> (Result<(), ExperimentError>, Vec<MethodSpec>) {
        let root = tempfile::tempdir().unwrap();
        claim(root.path(), &test_settings(first, vec![]), SEEDS).unwrap();
        let result = claim(root.path(), &test_settings(then, vec![]), SEEDS);
        let written: ExperimentSettings = read_json(&root.path().join(SETTINGS_FILE)).unwrap();
        (result, written.methods)
    }

    fn methods(list: &str) -> Vec<MethodSpec> {
        test_settings(list, vec![]).methods
    }

    #[test]
    fn methods_added_at_the_end_extend_the_experiment() {
        let (result, written) = claim_twice("src,dg", "src,dg,dg-star,dg@released");
        result.unwrap();
        assert_eq!(written, methods("src,dg,dg-star,dg@released"));
        // After SMG*, another SMG* leaves the SMG* suite where it was.
        let (result, _) = claim_twice("smg-star,dg", "smg-star,dg,smg-star@released");
        result.unwrap();
    }

    #[test]
    fn methods_dropped_reordered_or_moving_the_smg_suite_are_refused() {
        for (first, then) in [
            ("src,dg", "src"),
            ("src,dg", "dg,src"),
            ("src,dg", "dg-star,src,dg"),
            ("src,dg", "src,dg,smg-star"),
        ] {
            let (result, written) = claim_twice(first, then);
            let message = result.unwrap_err().to_string();
            assert!(message.contains("other settings"), "{then}: {message}");
            assert_eq!(written, methods(first), "{then} rewrote the settings");
        }
    }

    #[test]
    fn a_method_added_with_another_setting_changed_is_refused() {
        let root = tempfile::tempdir().unwrap();
        claim(root.path(), &test_settings("src,dg", vec![]), SEEDS).unwrap();
        let wider = ExperimentSettings {
            steps: 11,
            ..test_settings("src,dg,dg-star", vec![])
        };
        let message = claim(root.path(), &wider, SEEDS).unwrap_err().to_string();
        assert!(message.contains("steps: 10 there, 11 given"), "{message}");
    }

    #[test]
    fn the_video_images_reach_the_image_policys_evaluations_only() {
        let rendered = test_settings("src,dg", vec![]);
        // Settings files from before the choice are read as rendered, and
        // rendered settings are written as they were.
        let text = serde_json::to_string(&rendered).unwrap();
        assert!(!text.contains("images"), "{text}");
        assert_eq!(
            serde_json::from_str::<ExperimentSettings>(&text).unwrap(),
            rendered
        );
        let eval = |settings: &ExperimentSettings| {
            let target = eval_target(settings, "iox2:x", 1, 1);
            plan::eval_args("rope", Path::new("/s"), &target, Path::new("/o"))
        };
        let args = eval(&rendered);
        assert_eq!(args[args.len() - 2..], ["--cameras", "none"]);
        let video = ExperimentSettings {
            policy: PolicyKind::Image,
            images: ObservationImages::Video,
            ..rendered.clone()
        };
        video.check().unwrap();
        let args = eval(&video);
        assert_eq!(
            args[args.len() - 4..],
            ["--size", "96x56", "--images", "video"]
        );
        let plan = Plan::new(
            &video,
            plan::Seeds { base: 0, stride: 1 },
            Path::new("/x"),
            1,
        );
        for stage in &plan.data {
            assert!(!stage.args.contains(&"--images".to_string()), "{stage:?}");
        }
        let keypoints = ExperimentSettings {
            images: ObservationImages::Video,
            ..rendered
        };
        let message = keypoints.check().unwrap_err().to_string();
        assert!(
            message.contains("--images video is for --policy image"),
            "{message}"
        );
    }
}
