//! The stages of an experiment and the `deformgen` command of each, from
//! its settings: the data runs (the suites' states and each method's
//! training data), one training run per method, and one evaluation per
//! method and suite.
//!
//! The paper's design: DG and DG* (and DG under another preset) perturb
//! one stream of dynamics states (the task's seeds), so they train on the
//! same states; SMG* trains on its own rigid-grid states; 1 Src on the
//! source demonstration alone. The DG suite and the hard samples come from
//! a second stream of dynamics states that no method trains on (seeds as
//! if of states 1,000,000 on): its DG successes are the DG suite, its
//! failures the hard samples. The SMG* suite is the test split of the
//! SMG* run (the successes after its training ones), or of a run of its
//! own when SMG* is not among the methods.

use std::path::{Path, PathBuf};

use super::ExperimentSettings;
use super::commands::{EvalCommand, GenerateCommand, StageCameras, TrainCommand};
use super::method::MethodSpec;
use super::suites::Suite;
use crate::eval::Protocol;
use crate::eval::images::ObservationImages;
use crate::pipeline::generate::GenerateMethod;
use crate::pipeline::preset::Preset;

/// Where the suites' stream of states starts, in states of the training stream.
pub const SUITE_STREAM_OFFSET: u64 = 1_000_000;
/// The folder of the data runs.
pub const DATA_DIR: &str = "data";
/// The folder of the checkpoints.
pub const POLICIES_DIR: &str = "policies";
/// The folder of the evaluations.
pub const EVALS_DIR: &str = "evals";
/// The data run of the DG suite and the hard samples.
const SUITE_DG_RUN: &str = "suite-dg";
/// The data run of the SMG* suite when SMG* is not a method.
const SUITE_SMG_RUN: &str = "suite-smg-star";

/// A stage that runs one `deformgen` command.
#[derive(Clone, Debug, PartialEq)]
pub struct CommandStage {
    /// Its name in the ledger and the logs.
    pub stage: String,
    /// The command's arguments.
    pub args: Vec<String>,
}

/// A policy the experiment trains: a method's, or one of DG's data-scale
/// policies (DG on its first K demonstrations).
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyRow {
    /// Its label in the table and the ledger.
    pub label: String,
    /// Its folder name under `policies/` and `evals/`.
    pub folder: String,
    /// The method whose data it trains on.
    pub method: MethodSpec,
    /// Only the first this many of those demonstrations (all when none).
    pub episodes: Option<usize>,
    /// Its training seed.
    pub seed: u64,
    /// The label of the row it repeats with another seed (none for a row
    /// trained with the experiment's own seed).
    pub repeats: Option<String>,
}

impl PolicyRow {
    /// The same policy trained with `seed` on the same data, as a row of its own.
    fn with_seed(&self, seed: u64) -> Self {
        Self {
            label: format!("{} seed {seed}", self.label),
            folder: format!("{}-seed{seed}", self.folder),
            seed,
            repeats: Some(self.label.clone()),
            ..self.clone()
        }
    }
}

/// The method DG under our default preset, whose data the data-scale policies share.
pub const DG: MethodSpec = MethodSpec {
    method: GenerateMethod::Dg,
    preset: Preset::Default,
};

/// The policies of `settings`, in the table's order: each method's, then
/// DG's data-scale ones, each followed by its repeats with the further seeds.
pub fn policy_rows(settings: &ExperimentSettings) -> Vec<PolicyRow> {
    let methods = settings.methods.iter().map(|&method| PolicyRow {
        label: method.to_string(),
        folder: method.folder(),
        method,
        episodes: None,
        seed: settings.seed,
        repeats: None,
    });
    let scale = settings.scale.iter().map(|&k| PolicyRow {
        label: format!("dg N={k}"),
        folder: format!("dg-n{k}"),
        method: DG,
        episodes: Some(k),
        seed: settings.seed,
        repeats: None,
    });
    methods
        .chain(scale)
        .flat_map(|row| {
            let repeats: Vec<PolicyRow> = settings
                .more_seeds
                .iter()
                .map(|&s| row.with_seed(s))
                .collect();
            std::iter::once(row).chain(repeats)
        })
        .collect()
}

/// The experiment's stages and folders.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The data runs, in order.
    pub data: Vec<CommandStage>,
    /// Each suite and the folder (relative to the experiment) its states come from.
    pub suites: Vec<(Suite, PathBuf)>,
    /// Each policy's training run.
    pub train: Vec<(PolicyRow, CommandStage)>,
}

/// The task's seed of state 0 and stride, which the suites' stream offsets.
#[derive(Clone, Copy, Debug)]
pub struct Seeds {
    /// Seed of state 0.
    pub base: u64,
    /// Between states.
    pub stride: u64,
}

/// States to perturb for `demos` successes at `per_demo` states each.
fn states_for(demos: usize, per_demo: f64) -> u64 {
    (demos as f64 * per_demo).ceil().max(1.0) as u64
}

/// A data run's folder relative to the experiment.
pub fn data_folder(run: &str) -> PathBuf {
    Path::new(DATA_DIR).join(run)
}

/// The ledger name of data run `run`.
pub fn data_stage(run: &str) -> String {
    format!("generate {run}")
}

/// The ledger name of the data run that made `folder` (a path under the
/// experiment's data folder), if any.
pub fn data_stage_of(folder: &Path) -> Option<String> {
    let run = folder.strip_prefix(DATA_DIR).ok()?.components().next()?;
    Some(data_stage(&run.as_os_str().to_string_lossy()))
}

/// The checkpoint folder of the policy in `folder`, relative to the experiment.
pub fn policy_folder(folder: &str) -> PathBuf {
    Path::new(POLICIES_DIR).join(folder)
}

/// The evaluation folder of row `label` on `suite`, relative to the experiment.
pub fn eval_folder(label: &str, suite: Suite) -> PathBuf {
    Path::new(EVALS_DIR).join(label).join(suite.name())
}

/// The ledger name of the evaluation of row `label` on `suite`.
pub fn eval_stage(label: &str, suite: Suite) -> String {
    format!("eval {label} on {}", suite.name())
}

impl Plan {
    /// The stages of `settings` in experiment `root`, with `workers`
    /// parallel jobs in generation.
    pub fn new(settings: &ExperimentSettings, seeds: Seeds, root: &Path, workers: usize) -> Self {
        // The suites' stream of states, apart from the training one.
        let suite_seed = Some(seeds.base + seeds.stride * SUITE_STREAM_OFFSET);
        let cameras = StageCameras::of(settings.policy);
        let generate = |run: &str,
                        method: MethodSpec,
                        states: u64,
                        (train, test): (usize, usize),
                        seed: Option<u64>| {
            // A short yield is topped up (not 1 Src's one state).
            let most = states_for(train + test, settings.max_states_per_demo);
            let topped_up = method.method != GenerateMethod::Src && most > states;
            GenerateCommand {
                task: settings.task.clone(),
                method,
                states,
                train,
                test,
                workers,
                out: root.join(data_folder(run)),
                cameras,
                seed,
                max_states: topped_up.then_some(most),
                states_from: None,
                check: None,
            }
        };
        let stage = |run: &str, command: GenerateCommand| CommandStage {
            stage: data_stage(run),
            args: command.to_args(),
        };
        let per_demo = settings.states_per_demo;
        let mut data = Vec::new();
        let mut suites = Vec::new();
        if settings.test > 0 {
            let states = states_for(settings.test, per_demo);
            let command = generate(SUITE_DG_RUN, DG, states, (0, settings.test), suite_seed);
            data.push(stage(SUITE_DG_RUN, command));
        }
        suites.push((Suite::DgTest, data_folder(SUITE_DG_RUN).join("test")));
        let first_smg = settings
            .methods
            .iter()
            .find(|m| m.method == GenerateMethod::SmgStar);
        let mut smg_suite = None;
        let mut dynamics_before: Option<String> = None;
        for &method in &settings.methods {
            let run = method.folder();
            let mut command = match method.method {
                GenerateMethod::Src => generate(&run, method, 1, (1, 0), None),
                GenerateMethod::SmgStar => {
                    let wanted = settings.train + settings.test_others;
                    let test = settings.test_others;
                    if Some(&method) == first_smg {
                        smg_suite = Some(data_folder(&run).join("test"));
                    }
                    generate(
                        &run,
                        method,
                        states_for(wanted, per_demo),
                        (settings.train, test),
                        None,
                    )
                }
                GenerateMethod::Dg | GenerateMethod::DgStar => {
                    let mut command = generate(
                        &run,
                        method,
                        states_for(settings.train, per_demo),
                        (settings.train, 0),
                        None,
                    );
                    // One set of dynamics states for every DG row: each
                    // copies those the row before it made.
                    command.states_from = dynamics_before
                        .replace(run.clone())
                        .map(|before| root.join(data_folder(&before)));
                    command
                }
            };
            command.check = settings.check;
            data.push(stage(&run, command));
        }
        let train = policy_rows(settings)
            .into_iter()
            .map(|row| {
                let stage = train_stage(settings, &row, root);
                (row, stage)
            })
            .collect();
        if smg_suite.is_none() && settings.test_others > 0 {
            let smg = MethodSpec {
                method: GenerateMethod::SmgStar,
                preset: Preset::Default,
            };
            let states = states_for(settings.test_others, per_demo);
            let command = generate(
                SUITE_SMG_RUN,
                smg,
                states,
                (0, settings.test_others),
                suite_seed,
            );
            data.push(stage(SUITE_SMG_RUN, command));
            smg_suite = Some(data_folder(SUITE_SMG_RUN).join("test"));
        }
        suites.push((
            Suite::SmgTest,
            smg_suite.unwrap_or_else(|| data_folder(SUITE_SMG_RUN).join("test")),
        ));
        suites.push((Suite::Hard, data_folder(SUITE_DG_RUN).join("hard")));
        Self {
            data,
            suites,
            train,
        }
    }
}

/// The training run of `row`.
fn train_stage(settings: &ExperimentSettings, row: &PolicyRow, root: &Path) -> CommandStage {
    let dataset = root
        .join(data_folder(&row.method.folder()))
        .join("train/lerobot-v3");
    let command = TrainCommand {
        dataset,
        policy: settings.policy,
        steps: settings.steps,
        batch: settings.batch,
        seed: row.seed,
        threads: settings.threads,
        out: root.join(policy_folder(&row.folder)),
        episodes: row.episodes,
    };
    CommandStage {
        stage: format!("train {}", row.label),
        args: command.to_args(),
    }
}

/// How an evaluation stage reaches and runs its policy.
#[derive(Clone, Debug)]
pub struct EvalTarget<'a> {
    /// The `eval --policy` address.
    pub policy: &'a str,
    /// Actions executed from each answer before the next observation.
    pub replan: usize,
    /// Parallel episodes.
    pub workers: usize,
    /// What the cameras render.
    pub cameras: StageCameras,
    /// The images the policy is shown.
    pub images: ObservationImages,
}

/// The evaluation of `target` on the suite in `suite_dir` under the
/// released protocol, written to `out`.
pub fn eval_args(task: &str, suite_dir: &Path, target: &EvalTarget, out: &Path) -> Vec<String> {
    EvalCommand {
        task: task.into(),
        states: suite_dir.into(),
        policy: target.policy.into(),
        protocol: Protocol::Released,
        replan: target.replan,
        workers: target.workers,
        out: out.into(),
        cameras: target.cameras,
        images: target.images,
    }
    .to_args()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::test_settings as settings;

    const SEEDS: Seeds = Seeds {
        base: 1600,
        stride: 1,
    };

    fn value_after<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
        let i = args.iter().position(|a| a == flag)?;
        args.get(i + 1).map(String::as_str)
    }

    #[test]
    fn dg_and_dg_star_share_the_training_stream_and_the_suites_have_their_own() {
        let plan = Plan::new(
            &settings("src,smg-star,dg-star,dg", vec![]),
            SEEDS,
            Path::new("/x"),
            2,
        );
        let stages: Vec<&str> = plan.data.iter().map(|s| s.stage.as_str()).collect();
        assert_eq!(
            stages,
            [
                "generate suite-dg",
                "generate src",
                "generate smg-star",
                "generate dg-star",
                "generate dg"
            ]
        );
        let seed = |stage: &CommandStage| value_after(&stage.args, "--seed").map(String::from);
        assert_eq!(seed(&plan.data[0]).as_deref(), Some("1001600"));
        assert_eq!(seed(&plan.data[3]), None, "DG* on the task's own seeds");
        assert_eq!(seed(&plan.data[4]), None, "DG on the task's own seeds");
        // One set of dynamics states: DG copies those DG* made before it.
        let from =
            |stage: &CommandStage| value_after(&stage.args, "--states-from").map(String::from);
        assert_eq!(from(&plan.data[4]).as_deref(), Some("/x/data/dg-star"));
        assert_eq!(from(&plan.data[3]), None);
        assert_eq!(from(&plan.data[2]), None, "SMG* has its own states");
        assert_eq!(from(&plan.data[0]), None, "the suite has its own seeds");
        assert_eq!(value_after(&plan.data[3].args, "--states"), Some("300"));
        // SMG*'s own run holds its suite: 200 to train on, 50 to test.
        assert_eq!(value_after(&plan.data[2].args, "--states"), Some("375"));
        assert_eq!(value_after(&plan.data[2].args, "--test"), Some("50"));
        // A short yield is topped up to 5 states a demonstration; 1 Src never.
        assert_eq!(
            value_after(&plan.data[2].args, "--max-states"),
            Some("1250")
        );
        assert_eq!(
            value_after(&plan.data[4].args, "--max-states"),
            Some("1000")
        );
        assert_eq!(value_after(&plan.data[1].args, "--max-states"), None);
        let suites: Vec<(Suite, PathBuf)> = plan.suites.clone();
        assert_eq!(
            suites[0],
            (Suite::DgTest, PathBuf::from("data/suite-dg/test"))
        );
        assert_eq!(
            suites[1],
            (Suite::SmgTest, PathBuf::from("data/smg-star/test"))
        );
        assert_eq!(
            suites[2],
            (Suite::Hard, PathBuf::from("data/suite-dg/hard"))
        );
    }

    #[test]
    fn a_reference_check_is_asked_of_every_method_and_of_no_suite() {
        let settings = ExperimentSettings {
            check: Some("phystwin:0.25".parse().unwrap()),
            ..settings("src,dg", vec![])
        };
        let plan = Plan::new(&settings, SEEDS, Path::new("/x"), 2);
        let checks: Vec<(&str, Option<&str>)> = plan
            .data
            .iter()
            .map(|s| (s.stage.as_str(), value_after(&s.args, "--check")))
            .collect();
        assert_eq!(
            checks,
            [
                ("generate suite-dg", None),
                ("generate src", Some("phystwin:0.25")),
                ("generate dg", Some("phystwin:0.25")),
                ("generate suite-smg-star", None),
            ]
        );
    }

    #[test]
    fn data_scale_policies_train_on_the_first_k_of_dg() {
        let plan = Plan::new(&settings("src,dg", vec![50]), SEEDS, Path::new("/x"), 2);
        let labels: Vec<&str> = plan.train.iter().map(|(r, _)| r.label.as_str()).collect();
        assert_eq!(labels, ["src", "dg", "dg N=50"]);
        let (_, stage) = &plan.train[2];
        assert_eq!(value_after(&stage.args, "--episodes"), Some("50"));
        assert_eq!(
            value_after(&stage.args, "--dataset"),
            Some("/x/data/dg/train/lerobot-v3")
        );
        assert_eq!(
            value_after(&stage.args, "--out"),
            Some("/x/policies/dg-n50")
        );
        assert_eq!(value_after(&plan.train[1].1.args, "--episodes"), None);
        // The SMG* suite gets a run of its own when SMG* is not a method.
        assert!(
            plan.data
                .iter()
                .any(|s| s.stage == "generate suite-smg-star")
        );
    }

    #[test]
    fn further_seeds_repeat_every_policy_on_its_own_data() {
        let mut more = settings("src,dg", vec![50]);
        more.more_seeds = vec![7];
        let plan = Plan::new(&more, SEEDS, Path::new("/x"), 2);
        let rows: Vec<(&str, &str, u64)> = plan
            .train
            .iter()
            .map(|(r, _)| (r.label.as_str(), r.folder.as_str(), r.seed))
            .collect();
        assert_eq!(
            rows,
            [
                ("src", "src", 0),
                ("src seed 7", "src-seed7", 7),
                ("dg", "dg", 0),
                ("dg seed 7", "dg-seed7", 7),
                ("dg N=50", "dg-n50", 0),
                ("dg N=50 seed 7", "dg-n50-seed7", 7),
            ]
        );
        let (row, stage) = &plan.train[5];
        assert_eq!(row.repeats.as_deref(), Some("dg N=50"));
        assert_eq!(value_after(&stage.args, "--seed"), Some("7"));
        assert_eq!(value_after(&stage.args, "--episodes"), Some("50"));
        assert_eq!(
            value_after(&stage.args, "--dataset"),
            Some("/x/data/dg/train/lerobot-v3"),
            "the same data as the row it repeats"
        );
        assert_eq!(value_after(&plan.train[4].1.args, "--seed"), Some("0"));
        // No data run of its own: the same ones as without the seeds.
        assert_eq!(
            plan.data.len(),
            Plan::new(&settings("src,dg", vec![50]), SEEDS, Path::new("/x"), 2)
                .data
                .len()
        );
        // A seed twice, or the experiment's own, is refused.
        for seeds in [vec![0], vec![3, 3]] {
            more.more_seeds = seeds;
            assert!(
                more.check()
                    .unwrap_err()
                    .to_string()
                    .contains("--more-seeds"),
                "{:?}",
                more.more_seeds
            );
        }
    }

    #[test]
    fn scales_without_dg_or_beyond_train_are_refused() {
        assert!(settings("src,dg", vec![50, 100]).check().is_ok());
        let refused = |s: ExperimentSettings| s.check().unwrap_err().to_string();
        assert!(refused(settings("src,dg-star", vec![50])).contains("put dg in --methods"));
        assert!(refused(settings("dg", vec![200])).contains("--scale 200"));
        assert!(refused(settings("dg", vec![50, 50])).contains("--scale 50"));
    }
}
