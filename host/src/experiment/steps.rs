//! The experiment as named steps, each with the steps it needs done first:
//! `experiment` runs them in order, `experiment --stages` prints them as
//! JSON, and `experiment --only STEP` runs one alone, so that a launcher
//! (the Ray one) can run independent steps on different machines.

use serde::Serialize;

use super::ledger::Ledger;
use super::plan::{CommandStage, Plan, PolicyRow, data_stage, data_stage_of, eval_stage};
use super::suites::Suite;

/// The name of the step that writes the suites.
pub const SUITES_STEP: &str = "suites";

/// What a step does.
#[derive(Clone, Debug)]
pub enum StepKind {
    /// A data run (`generate`).
    Data(CommandStage),
    /// The suites written from the data runs' splits.
    Suites,
    /// A policy trained (when its data has a demonstration).
    Train(PolicyRow, CommandStage),
    /// A policy evaluated on a suite (when both exist).
    Eval(PolicyRow, Suite),
}

/// One step of an experiment.
#[derive(Clone, Debug)]
pub struct Step {
    /// Its name, as the ledger and `--only` name it.
    pub name: String,
    /// The steps that must be done before it.
    pub after: Vec<String>,
    /// What it does.
    pub kind: StepKind,
}

/// A step as `experiment --stages` prints it.
#[derive(Debug, Serialize)]
pub struct StepLine<'a> {
    /// Its name.
    pub stage: &'a str,
    /// The steps it needs done first.
    pub after: &'a [String],
}

impl Step {
    /// Whether the ledger has the step done and not stale: a command step
    /// with its command, every step after what it needs.
    pub fn done(&self, ledger: &Ledger) -> bool {
        let command = match &self.kind {
            StepKind::Data(stage) | StepKind::Train(_, stage) => Some(stage.args.as_slice()),
            StepKind::Suites | StepKind::Eval(..) => None,
        };
        ledger.done(&self.name, command, &self.after)
    }

    /// The step's line for `--stages`.
    pub fn line(&self) -> StepLine<'_> {
        StepLine {
            stage: &self.name,
            after: &self.after,
        }
    }
}

/// The name of the data run that trains `row`.
fn data_step_of(row: &PolicyRow) -> String {
    data_stage(&row.method.folder())
}

/// Every step of `plan`, in an order that runs each after what it needs
/// and gives each policy's row as early as it can: the data runs the
/// suites copy, the suites, then policy by policy its data run (the
/// first time one needs it), its training and its evaluations.
pub fn steps(plan: &Plan) -> Vec<Step> {
    let data = |stage: &CommandStage| Step {
        name: stage.stage.clone(),
        after: Vec::new(),
        kind: StepKind::Data(stage.clone()),
    };
    // The suites need only the data runs whose splits they copy.
    let copied: Vec<String> = plan
        .suites
        .iter()
        .filter_map(|(_, from)| data_stage_of(from))
        .collect();
    let feeding: Vec<&CommandStage> = plan
        .data
        .iter()
        .filter(|s| copied.contains(&s.stage))
        .collect();
    let mut steps: Vec<Step> = feeding.iter().map(|s| data(s)).collect();
    steps.push(Step {
        name: SUITES_STEP.into(),
        after: feeding.iter().map(|s| s.stage.clone()).collect(),
        kind: StepKind::Suites,
    });
    for (row, train) in &plan.train {
        let needed = data_step_of(row);
        let source = plan.data.iter().find(|d| d.stage == needed);
        if let Some(stage) = source
            && !steps.iter().any(|s| s.name == needed)
        {
            steps.push(data(stage));
        }
        steps.push(Step {
            name: train.stage.clone(),
            after: source.map(|d| d.stage.clone()).into_iter().collect(),
            kind: StepKind::Train(row.clone(), train.clone()),
        });
        for suite in Suite::ALL {
            steps.push(Step {
                name: eval_stage(&row.label, suite),
                after: vec![train.stage.clone(), SUITES_STEP.into()],
                kind: StepKind::Eval(row.clone(), suite),
            });
        }
    }
    steps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::plan::Seeds;
    use crate::experiment::test_settings;

    #[test]
    fn every_step_comes_after_the_steps_it_needs() {
        let settings = test_settings("src,dg", vec![50]);
        let seeds = Seeds {
            base: 1600,
            stride: 1,
        };
        let plan = Plan::new(&settings, seeds, std::path::Path::new("/x"), 2);
        let steps = steps(&plan);
        let names: Vec<&str> = steps.iter().map(|s| s.name.as_str()).collect();
        for (i, step) in steps.iter().enumerate() {
            for needed in &step.after {
                let at = names.iter().position(|n| n == needed);
                assert!(at.is_some_and(|at| at < i), "{} needs {needed}", step.name);
            }
        }
        // DG's data-scale policy trains on DG's data.
        let scale = steps.iter().find(|s| s.name == "train dg N=50").unwrap();
        assert_eq!(scale.after, ["generate dg"]);
        let eval = steps.iter().find(|s| s.name == "eval dg on hard").unwrap();
        assert_eq!(eval.after, ["train dg", SUITES_STEP]);
        // The suites copy the DG suite's run and SMG*'s own (no SMG* method here).
        let suites = steps.iter().find(|s| s.name == SUITES_STEP).unwrap();
        assert_eq!(
            suites.after,
            ["generate suite-dg", "generate suite-smg-star"]
        );
        // Data runs, suites, two methods and one scale row trained, each on three suites.
        assert_eq!(steps.len(), plan.data.len() + 1 + 3 + 3 * 3);
    }
}
