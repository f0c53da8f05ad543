//! The table's sections by distance from the source: per suite with
//! states, each evaluated row's successes per bin of each measure, beside
//! its training states' median and largest.

use std::fmt::Write as _;

use super::distance::{Measure, Spread};
use super::table::Table;

/// The Markdown sections of `table`, one per measure: per suite with
/// states, each evaluated row's successes per bin, and its training
/// states' median and largest.
pub fn markdown(table: &Table) -> String {
    let mut md = String::new();
    for measure in Measure::ALL {
        md.push_str(&section(table, measure));
    }
    md
}

/// The Markdown section of `table` in `measure`.
fn section(table: &Table, measure: Measure) -> String {
    let mut md = String::from(measure.section());
    let empty = Spread::default();
    for size in &table.suites {
        let spread = size.spreads.get(&measure).unwrap_or(&empty);
        if !spread.has_states() {
            continue;
        }
        let _ = write!(
            md,
            "\n### {} (median {}, largest {})\n\n| row | training states |",
            size.suite.name(),
            measure.show(spread.median),
            measure.show(spread.max)
        );
        for (bin, n) in spread.states.iter().enumerate() {
            let _ = write!(md, " {} ({n} states) |", measure.bin_name(bin));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(spread.states.len()));
        md.push('\n');
        for row in &table.rows {
            let Some(cell) = row.cells.get(&size.suite) else {
                continue;
            };
            let training = match &row.training {
                Some(t) if t.states_perturbed == 0 => {
                    format!("the source ({})", measure.show(Some(0.0)))
                }
                Some(t) => {
                    let s = t.spreads.get(&measure).unwrap_or(&empty);
                    format!("{} ({})", measure.show(s.median), measure.show(s.max))
                }
                None => "-".into(),
            };
            let _ = write!(md, "| {} | {training} |", row.label);
            for bin in cell.bins.get(&measure).into_iter().flatten() {
                let _ = write!(md, " {} of {} |", bin.successes, bin.n);
            }
            md.push('\n');
        }
    }
    md.push('\n');
    md
}
