//! `deformgen analyze --trajectories A --against B`: how far apart two
//! warp runs of the same states put the tool, phase by phase, beside how
//! far the first moved it from the source demonstration; a JSON and a
//! Markdown table.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use super::read_points;
use crate::episode::demo::Demo;
use crate::error::chain;
use crate::io::atomic::{write_atomically, write_json};
use crate::pipeline::trajectory_gap::{GapSummary, PhaseGap, phase_gaps, summarise};
use crate::pipeline::warp_run::{TrajectoryEntry, read_warped};
use crate::sim::particle_file::read_trajectory;

/// The gap file's contents: the runs compared, each state's gaps and their medians.
#[derive(serde::Serialize)]
struct GapFile<'a> {
    first: String,
    second: String,
    summary: &'a GapSummary,
    per_state: BTreeMap<u64, Vec<PhaseGap>>,
}

/// The successful entries of the warp run in `dir`.
fn entries(dir: &Path) -> Result<BTreeMap<u64, TrajectoryEntry>, String> {
    read_warped(dir).map_err(|e| {
        format!(
            "cannot read {}: {e} (is it a `deformgen warp --task` folder, or a `generate` run's trajectories?)",
            dir.join("index.jsonl").display()
        )
    })
}

/// Compares the warp runs in `first` and `second` on the states both
/// warped, and writes `trajectory_gap.json` and `trajectory_gap.md` to `out`.
pub fn run(first: &Path, second: &Path, out: &Path) -> Result<(), String> {
    let (a, b) = (entries(first)?, entries(second)?);
    let mut per_state = BTreeMap::new();
    // Each demonstration read, and each pair of source files compared, once.
    let mut demos: BTreeMap<&str, Demo> = BTreeMap::new();
    let mut same_sources: BTreeSet<(&str, &str)> = BTreeSet::new();
    for (state, ea) in &a {
        let Some(eb) = b.get(state) else { continue };
        let require_same = |what: &str, x: &str, y: &str| -> Result<(), String> {
            if read_points(Path::new(x))? == read_points(Path::new(y))? {
                return Ok(());
            }
            Err(format!(
                "state {state}: the two runs warped to different {what}s ({x} and {y}); compare runs of the same states"
            ))
        };
        require_same("target state", &ea.target_state, &eb.target_state)?;
        if same_sources.insert((&ea.source_state, &eb.source_state)) {
            require_same("source state", &ea.source_state, &eb.source_state)?;
        }
        if !demos.contains_key(ea.demo.as_str()) {
            let demo = Demo::from_file(Path::new(&ea.demo)).map_err(|e| chain(&e))?;
            demos.insert(&ea.demo, demo);
        }
        let demo = &demos[ea.demo.as_str()];
        let phases = ea
            .phases
            .ok_or_else(|| format!("state {state} of {} records no phases", first.display()))?;
        let read = |dir: &Path, e: &TrajectoryEntry| {
            read_trajectory(&dir.join(e.file.as_deref().unwrap_or_default())).map_err(|e| chain(&e))
        };
        let gaps = phase_gaps(
            &read(first, ea)?,
            &read(second, eb)?,
            &demo.commands,
            &phases,
        )
        .map_err(|e| format!("state {state}: {e}"))?;
        per_state.insert(*state, gaps);
    }
    if per_state.is_empty() {
        return Err(format!(
            "{} and {} warped no state in common",
            first.display(),
            second.display()
        ));
    }
    let summary = summarise(&per_state.values().cloned().collect::<Vec<_>>());
    let file = GapFile {
        first: first.display().to_string(),
        second: second.display().to_string(),
        summary: &summary,
        per_state,
    };
    write_json(&out.join("trajectory_gap.json"), &file).map_err(|e| chain(&e))?;
    let table = markdown(&summary, first, second);
    write_atomically(&out.join("trajectory_gap.md"), |w| {
        w.write_all(table.as_bytes())
    })
    .map_err(|e| chain(&e))?;
    print!("{table}");
    println!(
        "wrote trajectory_gap.json and trajectory_gap.md to {}",
        out.display()
    );
    Ok(())
}

/// The medians as a Markdown table.
fn markdown(summary: &GapSummary, first: &Path, second: &Path) -> String {
    let mut text = format!(
        "{} against {}, {} states in common (medians over states)\n\n| phase | mean gap (mm) | largest gap (mm) | largest angle (deg) | first's mean shift from the source (mm) |\n|---|---|---|---|---|\n",
        first.display(),
        second.display(),
        summary.states
    );
    for g in &summary.phases {
        let _ = writeln!(
            text,
            "| {} | {:.2} | {:.2} | {:.2} | {} |",
            g.phase,
            1000.0 * g.mean_gap_m,
            1000.0 * g.max_gap_m,
            g.max_angle_deg,
            g.mean_shift_m
                .map_or("-".into(), |m| format!("{:.1}", 1000.0 * m))
        );
    }
    text
}
