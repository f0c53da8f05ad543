//! The experiment's table, gathered from its files: per row (a method's
//! policy or an external one) and suite, the successes of n with the 95 %
//! Wilson interval and the rule that decided; each method's training data;
//! the stages' wall times; the paper's ACT figures beside ours.

use crate::pipeline::reference_check::CheckSummary;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

use super::distance::{BinCount, ByMeasure, Measured, Spread, by_bins, spreads, state_measures};
use super::ledger::Ledger;
use super::paper::{PAPER_NOTE, act_success};
use super::plan::{EVALS_DIR, data_folder, eval_folder, policy_rows};
use super::suites::{SUITES_DIR, Suite, read_suite};
use super::{ExperimentError, ExperimentSettings, io_error, read_json};
use crate::eval::results::{Summary, wilson_95};
use crate::eval::{EPISODES_FILE, SUMMARY_FILE};

/// The table files in an experiment.
pub const TABLE_JSON: &str = "table.json";
/// See [`TABLE_JSON`].
pub const TABLE_MD: &str = "table.md";

/// One suite's size.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SuiteSize {
    /// The suite.
    pub suite: Suite,
    /// Its states (0: empty, or not built yet).
    pub states: usize,
    /// Whether the suites stage has built it.
    pub built: bool,
    /// How far its states lie from the source, in each measure.
    #[serde(default)]
    pub spreads: ByMeasure<Spread>,
}

/// A row's training data (methods only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Training {
    /// Training demonstrations.
    pub demos: u64,
    /// States perturbed for them.
    pub states_perturbed: u64,
    /// Synthesis successes over states perturbed.
    pub synthesis_success_rate: f64,
    /// How far the training demonstrations' states lie from the source,
    /// in each measure.
    #[serde(default)]
    pub spreads: ByMeasure<Spread>,
    /// The data run's check against the reference integrator, if asked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_check: Option<CheckSummary>,
}

/// One row's result on one suite.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Successful episodes.
    pub successes: u64,
    /// Episodes.
    pub n: u64,
    /// Successes over episodes.
    pub rate: f64,
    /// Its 95 % Wilson interval.
    pub wilson_95: [f64; 2],
    /// The rule that decided the episodes (none when no episode ran to its end).
    pub rule: Option<String>,
    /// Successes per bin of each measure of the states against the source.
    #[serde(default)]
    pub bins: ByMeasure<Vec<BinCount>>,
}

/// A row of the table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// The method (`dg`, `dg@released`) or the external policy's label.
    pub label: String,
    /// Whether the experiment trained it (else it was added by `experiment eval`).
    pub trained: bool,
    /// Its training seed (none for an external policy).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The row it repeats with another seed, if it does.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repeats: Option<String>,
    /// Its training data: for a method whose data run is done (none for
    /// an external policy, or a method not generated yet).
    pub training: Option<Training>,
    /// Its result per suite evaluated.
    pub cells: BTreeMap<Suite, Cell>,
    /// The paper's ACT success rate (percent) per suite, where the paper has one.
    pub paper: BTreeMap<Suite, f64>,
}

/// A stage's wall time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// The stage.
    pub stage: String,
    /// Seconds.
    pub wall_s: f64,
}

/// The whole table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Table {
    /// The experiment's settings.
    pub settings: ExperimentSettings,
    /// The evaluation protocol.
    pub protocol: String,
    /// The suites.
    pub suites: Vec<SuiteSize>,
    /// The rows.
    pub rows: Vec<Row>,
    /// What the paper's figures are.
    pub paper: String,
    /// The finished stages' wall times.
    pub stages: Vec<StageTime>,
    /// Their sum.
    pub wall_s: f64,
}

/// The cell of the evaluation in `dir`, of a suite whose states measure `measured`.
fn cell(dir: &Path, measured: &BTreeMap<u64, Measured>) -> Result<Cell, ExperimentError> {
    let summary: Summary = read_json(&dir.join(SUMMARY_FILE))?;
    let episodes = dir.join(EPISODES_FILE);
    let text = std::fs::read_to_string(&episodes).map_err(io_error(&episodes))?;
    let lines: Vec<serde_json::Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    let rule = lines
        .iter()
        .find_map(|v| v["outcome"]["rule"].as_str().map(String::from));
    Ok(Cell {
        successes: summary.successes,
        n: summary.episodes,
        rate: summary.success_rate,
        wilson_95: wilson_95(summary.successes, summary.episodes),
        rule,
        bins: by_bins(&lines, measured),
    })
}

/// The training data of the data run `run`, if it is done.
pub(super) fn training(root: &Path, run: &str) -> Result<Option<Training>, ExperimentError> {
    let file = root.join(data_folder(run)).join("stats.json");
    if !file.is_file() {
        return Ok(None);
    }
    let stats: serde_json::Value = read_json(&file)?;
    let number = |key: &str| stats[key].as_u64().unwrap_or(0);
    Ok(Some(Training {
        demos: number("train"),
        states_perturbed: number("states_perturbed"),
        synthesis_success_rate: stats["synthesis_success_rate"].as_f64().unwrap_or(0.0),
        spreads: ByMeasure::new(),
        reference_check: serde_json::from_value(stats["reference_check"].clone()).ok(),
    }))
}

/// The row labels that evaluations in the ledger name, in order, other than `methods`.
fn external_labels(ledger: &Ledger, methods: &[String]) -> Vec<String> {
    let mut labels: Vec<String> = Vec::new();
    for record in ledger.records() {
        let Some((label, _)) = record
            .stage
            .strip_prefix("eval ")
            .and_then(|r| r.rsplit_once(" on "))
        else {
            continue;
        };
        if !methods.iter().any(|m| m == label) && !labels.iter().any(|l| l == label) {
            labels.push(label.into());
        }
    }
    labels
}

impl Table {
    /// The table of experiment `root` as its files and ledger stand.
    pub fn gather(
        root: &Path,
        settings: &ExperimentSettings,
        ledger: &Ledger,
    ) -> Result<Self, ExperimentError> {
        let task = Path::new(&settings.task)
            .file_stem()
            .map_or(settings.task.clone(), |s| s.to_string_lossy().into_owned());
        let mut suites = Vec::new();
        let mut measured = BTreeMap::new();
        for suite in Suite::ALL {
            let dir = root.join(SUITES_DIR).join(suite.name());
            let info = read_suite(&dir).ok();
            let suite_measured = match info {
                Some(_) => state_measures(&dir.join("states"))?,
                None => BTreeMap::new(),
            };
            suites.push(SuiteSize {
                suite,
                states: info.as_ref().map_or(0, |i| i.states),
                built: info.is_some(),
                spreads: spreads(suite_measured.values()),
            });
            measured.insert(suite, suite_measured);
        }
        let cells = |folder: &str| -> Result<BTreeMap<Suite, Cell>, ExperimentError> {
            let mut cells = BTreeMap::new();
            for (&suite, suite_measured) in &measured {
                let dir = root.join(eval_folder(folder, suite));
                if dir.join(SUMMARY_FILE).is_file() {
                    cells.insert(suite, cell(&dir, suite_measured)?);
                }
            }
            Ok(cells)
        };
        let mut rows = Vec::new();
        // Each data run's training states, read once for all the rows trained on them.
        let mut trained_on: BTreeMap<String, BTreeMap<u64, Measured>> = BTreeMap::new();
        let own = policy_rows(settings);
        for row in &own {
            let paper = match (row.method.paper_method(), row.episodes, &row.repeats) {
                (Some(m), None, None) => Suite::ALL
                    .into_iter()
                    .filter_map(|s| act_success(&task, s, m).map(|v| (s, v)))
                    .collect(),
                _ => BTreeMap::new(),
            };
            let run = row.method.folder();
            let mut training = training(root, &run)?;
            if let Some(t) = &mut training {
                if !trained_on.contains_key(&run) {
                    let states = root.join(data_folder(&run)).join("train").join("states");
                    trained_on.insert(run.clone(), state_measures(&states)?);
                }
                // A data-scale row trains on the first k demonstrations.
                let k = row.episodes.unwrap_or(usize::MAX);
                t.demos = t.demos.min(k as u64);
                t.spreads = spreads(trained_on[&run].values().take(k));
            }
            rows.push(Row {
                label: row.label.clone(),
                trained: true,
                seed: Some(row.seed),
                repeats: row.repeats.clone(),
                training,
                cells: cells(&row.folder)?,
                paper,
            });
        }
        let methods: Vec<String> = own.into_iter().map(|r| r.label).collect();
        for label in external_labels(ledger, &methods) {
            if root.join(EVALS_DIR).join(&label).is_dir() {
                rows.push(Row {
                    cells: cells(&label)?,
                    label,
                    trained: false,
                    seed: None,
                    repeats: None,
                    training: None,
                    paper: BTreeMap::new(),
                });
            }
        }
        let stages: Vec<StageTime> = ledger
            .records()
            .iter()
            .map(|r| StageTime {
                stage: r.stage.clone(),
                wall_s: r.wall_s,
            })
            .collect();
        Ok(Self {
            settings: settings.clone(),
            protocol: "released (30 settling frames, 900 policy frames, one rollout per state)"
                .into(),
            suites,
            rows,
            paper: PAPER_NOTE.into(),
            wall_s: stages.iter().map(|s| s.wall_s).sum(),
            stages,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::eval::images::ObservationImages;
    use crate::experiment::distance::Measure;
    use crate::experiment::test_settings;
    use crate::pipeline::reference_check::Spread as CheckSpread;
    use crate::sim::integrator::IntegratorKind;

    fn spread(states: Vec<u64>, median: f64, max: f64) -> Spread {
        Spread {
            states,
            median: Some(median),
            max: Some(max),
        }
    }

    #[test]
    fn the_markdown_says_which_cells_are_empty_untrained_or_measured() {
        let cell = Cell {
            successes: 1,
            n: 4,
            rate: 0.25,
            wilson_95: wilson_95(1, 4),
            rule: Some("released-eval".into()),
            bins: Measure::ALL
                .into_iter()
                .map(|m| {
                    let bins = vec![
                        BinCount { successes: 1, n: 2 },
                        BinCount { successes: 0, n: 2 },
                    ];
                    (m, bins)
                })
                .collect(),
        };
        let training = |demos| Training {
            demos,
            states_perturbed: 3,
            synthesis_success_rate: demos as f64 / 3.0,
            spreads: ByMeasure::from([
                (Measure::Shift, spread(vec![3, 0], 0.012, 0.02)),
                (Measure::Turn, spread(vec![3, 0], 12.0, 20.0)),
            ]),
            reference_check: None,
        };
        let checked = Training {
            reference_check: Some(CheckSummary {
                integrator: Some(IntegratorKind::Xpbd),
                reference: IntegratorKind::Phystwin,
                fraction: 0.5,
                chosen: 2,
                episodes: 2,
                verdict_agreement: 0.5,
                agreement_by_rule: BTreeMap::from([("released".into(), 0.5)]),
                successes: [1, 2],
                disagreeing_states: vec![3],
                chamfer_of_extent: Some(CheckSpread {
                    p50: 0.0125,
                    p95: 0.03,
                    max: 0.04,
                }),
                settled_of_extent: None,
            }),
            ..training(1)
        };
        let table = Table {
            settings: test_settings("src,dg@released", Vec::new()),
            protocol: "released".into(),
            suites: vec![
                SuiteSize {
                    suite: Suite::DgTest,
                    states: 4,
                    built: true,
                    spreads: ByMeasure::from([
                        (Measure::Shift, spread(vec![2, 2], 0.03, 0.05)),
                        (Measure::Turn, spread(vec![2, 2], 30.0, 50.0)),
                    ]),
                },
                SuiteSize {
                    suite: Suite::SmgTest,
                    states: 0,
                    built: true,
                    spreads: ByMeasure::new(),
                },
            ],
            rows: vec![
                Row {
                    label: "src".into(),
                    trained: true,
                    seed: Some(0),
                    repeats: None,
                    training: Some(checked),
                    cells: BTreeMap::from([(Suite::DgTest, cell.clone())]),
                    paper: BTreeMap::from([(Suite::DgTest, 0.0)]),
                },
                Row {
                    label: "src seed 1".into(),
                    trained: true,
                    seed: Some(1),
                    repeats: Some("src".into()),
                    training: Some(training(1)),
                    cells: BTreeMap::from([(
                        Suite::DgTest,
                        Cell {
                            successes: 3,
                            rate: 0.75,
                            ..cell.clone()
                        },
                    )]),
                    paper: BTreeMap::new(),
                },
                Row {
                    label: "dg@released".into(),
                    trained: true,
                    seed: Some(0),
                    repeats: None,
                    training: Some(training(0)),
                    cells: BTreeMap::new(),
                    paper: BTreeMap::new(),
                },
            ],
            paper: PAPER_NOTE.into(),
            stages: vec![StageTime {
                stage: "generate src".into(),
                wall_s: 2.0,
            }],
            wall_s: 2.0,
        };
        let md = super::super::report::markdown(&table);
        let line = |label: &str| {
            md.lines()
                .find(|l| l.starts_with(&format!("| {label} |")))
                .unwrap_or_else(|| panic!("no row {label} in\n{md}"))
                .to_string()
        };
        assert!(line("src").contains("1 of 4 (25.0 %, 4.6-69.9 %)"), "{md}");
        assert!(line("src").contains("empty suite"), "{md}");
        assert!(
            line("src").contains("| 0.0 % |"),
            "the paper's figure: {md}"
        );
        assert!(line("dg@released").contains("no policy: no training demonstrations"));
        assert!(md.contains("Rule deciding success: released-eval."), "{md}");
        assert!(
            md.contains("| src | xpbd, phystwin | 2 of 2 | 50.0 % | 1, 2 | 1.25 / 3.00 / 4.00 % |"),
            "the reference check: {md}"
        );
        assert!(!md.contains("video codec"), "{md}");
        assert!(md.contains("| all stages | 2.0 |"), "{md}");
        // Over the seeds: the row and its repeat, each seed's count and the mean.
        let seeds = md
            .split("## Over the training seeds")
            .nth(1)
            .unwrap_or_else(|| panic!("no seeds section in\n{md}"));
        assert!(
            seeds.contains("| src | 0, 1 | 1, 3 of 4 (mean 50.0 %) | not evaluated |"),
            "{md}"
        );
        assert!(!seeds.contains("| dg@released |"), "not repeated: {md}");
        // By distance: the suite with states only, its bins' sizes, the row's bins.
        let section = md
            .split("## Success by the state's distance from the source")
            .nth(1)
            .and_then(|rest| rest.split("## Success by the state's turn").next())
            .unwrap_or_else(|| panic!("no distance section in\n{md}"));
        assert!(
            section.contains("### dg-test (median 3.0 cm, largest 5.0 cm)"),
            "{md}"
        );
        assert!(
            !section.contains("### smg-test"),
            "an empty suite has no bins: {md}"
        );
        assert!(
            section.contains("| < 3 cm (2 states) | 3-6 cm (2 states) |"),
            "{md}"
        );
        assert!(
            section.contains("| src | 1.2 cm (2.0 cm) | 1 of 2 | 0 of 2 |"),
            "{md}"
        );
        assert!(!section.contains("| dg@released |"), "not evaluated: {md}");
        assert!(
            !section.contains("deg"),
            "the turns have their own section: {md}"
        );
        let turns = md
            .split("## Success by the state's turn from the source")
            .nth(1)
            .unwrap_or_else(|| panic!("no turn section in\n{md}"));
        assert!(
            turns.contains("### dg-test (median 30.0 deg, largest 50.0 deg)"),
            "{md}"
        );
        assert!(
            turns.contains("| < 20 deg (2 states) | 20-45 deg (2 states) |"),
            "{md}"
        );
        assert!(
            turns.contains("| src | 12.0 deg (20.0 deg) | 1 of 2 | 0 of 2 |"),
            "{md}"
        );
        let video = Table {
            settings: ExperimentSettings {
                images: ObservationImages::Video,
                ..table.settings.clone()
            },
            ..table
        };
        let md = super::super::report::markdown(&video);
        assert!(
            md.contains("images passed through the datasets' video codec"),
            "{md}"
        );
    }
}
