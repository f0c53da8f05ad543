//! The experiment's table as its reader sees it: the Markdown report
//! (the cells, each method's training data and reference check, the
//! stages' wall times, the seeds' and the distance bins' sections) and
//! the two table files.

use std::fmt::Write as _;
use std::path::Path;

use super::table::{TABLE_JSON, TABLE_MD, Table};
use super::{ExperimentError, distance_report, io_error, seeds};
use crate::eval::images::ObservationImages;
use crate::io::atomic::{write_atomically, write_json};
use crate::pipeline::reference_check::CheckSummary;

/// `table` as Markdown.
pub fn markdown(table: &Table) -> String {
    let s = &table.settings;
    let mut md = String::new();
    let _ = writeln!(
        md,
        "# Experiment: {}, {} policy\n\n{} training demonstrations asked per method, {} steps, batch {}, seed {}; evaluation protocol: {}{}.\nEach cell: successes of n (rate, 95 % Wilson interval). Columns marked \"paper\" are {}, not ours.\n",
        s.task,
        s.policy.name(),
        s.train,
        s.steps,
        s.batch,
        s.seed,
        table.protocol,
        match s.images {
            ObservationImages::Rendered => "",
            ObservationImages::Video =>
                "; the policies' images passed through the datasets' video codec",
        },
        table.paper
    );
    md.push_str("| row | training demonstrations (synthesis yield) |");
    for size in &table.suites {
        let _ = write!(md, " {} ({} states) |", size.suite.name(), size.states);
    }
    for size in &table.suites {
        let _ = write!(md, " paper: {} |", size.suite.name());
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(2 * table.suites.len()));
    md.push('\n');
    for row in &table.rows {
        let training = match &row.training {
            Some(t) if t.states_perturbed == 0 => {
                format!("{} (the source demonstration)", t.demos)
            }
            Some(t) => format!(
                "{} ({:.0} % of {} states)",
                t.demos,
                100.0 * t.synthesis_success_rate,
                t.states_perturbed
            ),
            None if row.trained => "not generated yet".into(),
            None => "external".into(),
        };
        let _ = write!(md, "| {} | {training} |", row.label);
        let untrained = row.training.as_ref().is_some_and(|t| t.demos == 0);
        for size in &table.suites {
            let text = match (row.cells.get(&size.suite), size.states) {
                (None, _) if untrained => "no policy: no training demonstrations".into(),
                (None, _) if !size.built => "suite not built yet".into(),
                (Some(c), _) => format!(
                    "{} of {} ({:.1} %, {:.1}-{:.1} %)",
                    c.successes,
                    c.n,
                    100.0 * c.rate,
                    100.0 * c.wilson_95[0],
                    100.0 * c.wilson_95[1]
                ),
                (None, 0) => "empty suite".into(),
                (None, _) => "not evaluated".into(),
            };
            let _ = write!(md, " {text} |");
        }
        for size in &table.suites {
            let text = row
                .paper
                .get(&size.suite)
                .map_or("-".into(), |v| format!("{v:.1} %"));
            let _ = write!(md, " {text} |");
        }
        md.push('\n');
    }
    let mut rules: Vec<&str> = table
        .rows
        .iter()
        .flat_map(|r| r.cells.values().filter_map(|c| c.rule.as_deref()))
        .collect();
    rules.sort_unstable();
    rules.dedup();
    let rules = match rules.is_empty() {
        true => "none (no episode ran to its end)".to_string(),
        false => rules.join(", "),
    };
    let _ = writeln!(md, "\nRule deciding success: {rules}.\n");
    md.push_str(&reference_check(table));
    md.push_str("| stage | wall time (s) |\n|---|---|\n");
    for stage in &table.stages {
        let _ = writeln!(md, "| {} | {:.1} |", stage.stage, stage.wall_s);
    }
    let _ = writeln!(md, "| all stages | {:.1} |\n", table.wall_s);
    md.push_str(&seeds::markdown(table));
    md.push_str(&distance_report::markdown(table));
    md
}

/// Each method's reference check as a Markdown table (nothing when none was asked).
fn reference_check(table: &Table) -> String {
    let checked: Vec<(&str, &CheckSummary)> = table
        .rows
        .iter()
        .filter_map(|r| {
            let check = r.training.as_ref()?.reference_check.as_ref()?;
            Some((r.label.as_str(), check))
        })
        .collect();
    if checked.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "Each method's data executed again by the reference integrator (`--check`): episodes checked, deciding verdicts that agree, successes under each integrator, and the Chamfer distance every 30th frame as a share of the object's extent.\n\n| row | integrator, reference | checked | verdict agreement | successes (run, reference) | Chamfer p50 / p95 / max |\n|---|---|---|---|---|---|\n",
    );
    for (label, c) in checked {
        let integrator = c.integrator.map_or("-".into(), |i| i.to_string());
        let chamfer = c.chamfer_of_extent.map_or("-".into(), |s| {
            format!(
                "{:.2} / {:.2} / {:.2} %",
                100.0 * s.p50,
                100.0 * s.p95,
                100.0 * s.max
            )
        });
        let _ = writeln!(
            md,
            "| {label} | {integrator}, {} | {} of {} | {:.1} % | {}, {} | {chamfer} |",
            c.reference,
            c.episodes,
            c.chosen,
            100.0 * c.verdict_agreement,
            c.successes[0],
            c.successes[1],
        );
    }
    md.push('\n');
    md
}

/// Writes `table` as `table.json` and `table.md` into `root`.
pub fn write(table: &Table, root: &Path) -> Result<(), ExperimentError> {
    let json = root.join(TABLE_JSON);
    write_json(&json, table).map_err(io_error(&json))?;
    let md = root.join(TABLE_MD);
    let text = markdown(table);
    write_atomically(&md, |w| std::io::Write::write_all(w, text.as_bytes())).map_err(io_error(&md))
}
