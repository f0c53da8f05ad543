//! The table's rows over their training seeds: a row trained with the
//! experiment's seed beside its repeats with `--more-seeds` (the same
//! data, other weights and batches), each seed's successes and their mean
//! per suite, so that a gap between two methods can be told from what the
//! seed alone moves.

use std::fmt::Write as _;

use super::table::{Row, Table};

/// The rows of `table` that repeat `row` with other seeds.
fn repeats<'a>(table: &'a Table, row: &'a Row) -> impl Iterator<Item = &'a Row> {
    table
        .rows
        .iter()
        .filter(move |r| r.repeats.as_deref() == Some(row.label.as_str()))
}

/// The Markdown section of `table` (empty when no row is repeated).
pub fn markdown(table: &Table) -> String {
    let repeated: Vec<(&Row, Vec<&Row>)> = table
        .rows
        .iter()
        .filter(|r| r.repeats.is_none())
        .map(|r| (r, repeats(table, r).collect::<Vec<_>>()))
        .filter(|(_, more)| !more.is_empty())
        .collect();
    if repeated.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "## Over the training seeds\n\nEach row trained again with other seeds on the same data: every seed's successes (the experiment's own seed first) and their mean rate.\n\n| row | seeds |",
    );
    for size in &table.suites {
        let _ = write!(md, " {} |", size.suite.name());
    }
    md.push_str("\n|---|---|");
    md.push_str(&"---|".repeat(table.suites.len()));
    md.push('\n');
    for (row, more) in repeated {
        let all: Vec<&Row> = std::iter::once(row).chain(more).collect();
        let seeds: Vec<String> = all
            .iter()
            .map(|r| r.seed.map_or("-".into(), |s| s.to_string()))
            .collect();
        let _ = write!(md, "| {} | {} |", row.label, seeds.join(", "));
        for size in &table.suites {
            let cells: Vec<_> = all.iter().map(|r| r.cells.get(&size.suite)).collect();
            let counts: Vec<String> = cells
                .iter()
                .map(|c| c.map_or("-".into(), |c| c.successes.to_string()))
                .collect();
            let rates: Vec<f64> = cells.iter().flatten().map(|c| c.rate).collect();
            let text = match cells.iter().flatten().next() {
                Some(first) => format!(
                    "{} of {} (mean {:.1} %)",
                    counts.join(", "),
                    first.n,
                    100.0 * rates.iter().sum::<f64>() / rates.len() as f64
                ),
                None => "not evaluated".into(),
            };
            let _ = write!(md, " {text} |");
        }
        md.push('\n');
    }
    md.push('\n');
    md
}
