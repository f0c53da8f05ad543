//! `deformgen analyze`: the state-coverage figure of the paper for one or
//! more perturbation runs: each state split into a rigid part and a
//! non-rigid residual against the source, PCA of all states, PNG plots and
//! a JSON and Markdown table per strategy; top views of warped
//! trajectories, and how far two warp runs' trajectories lie apart.

use crate::error::chain;
use clap::Args;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::read_points;
use crate::analysis::coverage::{Coverage, Group, analyse};
use crate::analysis::plots::{Series, Style, plot};
use crate::io::atomic::{write_atomically, write_json};
use crate::pipeline::state_index::{SOURCE_FILE, read_written};
use crate::pipeline::warp_run::read_warped;

/// Options of `analyze`.
#[derive(Debug, Args)]
pub struct AnalyzeArgs {
    /// A folder written by `deformgen perturb` (repeat for several strategies).
    #[arg(long = "states", required_unless_present = "trajectories")]
    states: Vec<PathBuf>,
    /// A folder written by `deformgen warp --task`: draws its first trajectories over their states.
    #[arg(long)]
    trajectories: Option<PathBuf>,
    /// A second warp run of the same states: writes how far apart its
    /// trajectories and those of `--trajectories` are, phase by phase.
    #[arg(long, requires = "trajectories")]
    against: Option<PathBuf>,
    /// How many trajectories to draw.
    #[arg(long, default_value_t = 4)]
    count: usize,
    /// Folder for `coverage.json`, `coverage.md`, `pca.png` and `rigid_vs_residual.png`.
    #[arg(long)]
    out: PathBuf,
}

/// Reads one run: its source and its written states, grouped under its strategy.
fn read_run(dir: &Path) -> Result<(Vec<[f32; 3]>, Group), String> {
    let entries = read_written(dir).map_err(|e| {
        format!(
            "cannot read {}: {e} (is it a `deformgen perturb` folder?)",
            dir.join("index.jsonl").display()
        )
    })?;
    let source = read_points(&dir.join(SOURCE_FILE))?;
    let strategy = entries
        .values()
        .next()
        .map_or_else(|| dir.display().to_string(), |e| e.strategy.clone());
    let mut states = Vec::with_capacity(entries.len());
    for (index, entry) in &entries {
        let file = dir.join(entry.file.as_deref().unwrap_or_default());
        let x = read_points(&file)?;
        if x.len() != source.len() {
            return Err(format!(
                "{} has {} particles but the source has {}",
                file.display(),
                x.len(),
                source.len()
            ));
        }
        states.push((*index, x));
    }
    Ok((source, Group { strategy, states }))
}

/// Runs `analyze`.
pub fn run(args: &AnalyzeArgs) -> Result<(), String> {
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    if let Some(dir) = &args.trajectories {
        draw_trajectories(dir, args.count, &args.out)?;
        if let Some(second) = &args.against {
            super::analyze_gap::run(dir, second, &args.out)?;
        }
    }
    if args.states.is_empty() {
        return Ok(());
    }
    coverage(args)
}

/// Top views of the first `count` trajectories of `dir` over their source and target states.
fn draw_trajectories(dir: &Path, count: usize, out: &Path) -> Result<(), String> {
    let entries = read_warped(dir).map_err(|e| {
        format!(
            "cannot read {}: {e} (is it a `deformgen warp --task` folder?)",
            dir.join("index.jsonl").display()
        )
    })?;
    for entry in entries.values().take(count) {
        let file = dir.join(entry.file.as_deref().unwrap_or_default());
        let warped = crate::sim::particle_file::read_trajectory(&file).map_err(|e| chain(&e))?;
        let demo =
            crate::episode::demo::Demo::from_file(Path::new(&entry.demo)).map_err(|e| chain(&e))?;
        let top =
            |points: Vec<[f32; 3]>| points.iter().map(|p| (p[0] as f64, p[1] as f64)).collect();
        let path = |poses: &[[f32; 8]]| poses.iter().map(|p| (p[0] as f64, p[1] as f64)).collect();
        let series = [
            Series {
                name: "source state",
                points: top(read_points(Path::new(&entry.source_state))?),
                style: Style::Cloud,
            },
            Series {
                name: "target state",
                points: top(read_points(Path::new(&entry.target_state))?),
                style: Style::Cloud,
            },
            Series {
                name: "source trajectory",
                points: path(&demo.commands),
                style: Style::Line,
            },
            Series {
                name: "warped trajectory",
                points: path(&warped),
                style: Style::Line,
            },
        ];
        let file = out.join(format!("warp_{:06}.png", entry.state));
        plot(
            &file,
            &format!(
                "State {}, {} warp, seen from above",
                entry.state, entry.method
            ),
            ("x (m)", "y (m)"),
            &series,
        )?;
        println!("wrote {}", file.display());
    }
    Ok(())
}

/// The coverage analysis of the `--states` folders.
fn coverage(args: &AnalyzeArgs) -> Result<(), String> {
    let mut source: Option<(PathBuf, Vec<[f32; 3]>)> = None;
    let mut groups: Vec<Group> = Vec::new();
    for dir in &args.states {
        let (run_source, mut group) = read_run(dir)?;
        match &source {
            None => source = Some((dir.clone(), run_source)),
            Some((first, s)) if *s != run_source => {
                return Err(format!(
                    "{} and {} start from different source states; analyse runs of one task and demonstration together",
                    first.display(),
                    dir.display()
                ));
            }
            Some(_) => {}
        }
        if groups.iter().any(|g| g.strategy == group.strategy) {
            group.strategy = format!("{} ({})", group.strategy, dir.display());
        }
        groups.push(group);
    }
    let (_, source) = source.ok_or("give at least one --states folder")?;
    let coverage = analyse(&source, &groups);
    write_json(&args.out.join("coverage.json"), &coverage).map_err(|e| chain(&e))?;
    let table = markdown(&coverage);
    write_atomically(&args.out.join("coverage.md"), |w| {
        w.write_all(table.as_bytes())
    })
    .map_err(|e| chain(&e))?;
    let series = |f: fn(&crate::analysis::coverage::StatePoint) -> (f64, f64)| {
        groups
            .iter()
            .map(|g| Series {
                name: &g.strategy,
                style: Style::Points,
                points: coverage
                    .states
                    .iter()
                    .filter(|s| s.strategy == g.strategy)
                    .map(f)
                    .collect(),
            })
            .collect::<Vec<_>>()
    };
    let [e1, e2] = coverage.explained.map(|e| 100.0 * e);
    plot(
        &args.out.join("pca.png"),
        "States on the first two principal components",
        (
            &format!("PC1 ({e1:.0} % of variance), m"),
            &format!("PC2 ({e2:.0} %), m"),
        ),
        &series(|s| (s.pc[0], s.pc[1])),
    )?;
    plot(
        &args.out.join("rigid_vs_residual.png"),
        "Rigid motion against non-rigid residual",
        (
            "rigid part: RMS particle motion (cm)",
            "non-rigid residual RMS (cm)",
        ),
        &series(|s| (100.0 * s.split.rigid_rms, 100.0 * s.split.residual_rms)),
    )?;
    print!("{table}");
    println!(
        "wrote coverage.json, coverage.md, pca.png and rigid_vs_residual.png to {}",
        args.out.display()
    );
    Ok(())
}

/// The per-strategy table.
fn markdown(coverage: &Coverage) -> String {
    let mut text = String::from(
        "| strategy | states | median rotation (deg) | median translation (cm) | median rigid RMS motion (cm) | median residual RMS (cm) | max residual RMS (cm) | PC spread (cm) |\n|---|---|---|---|---|---|---|---|\n",
    );
    for s in &coverage.strategies {
        let _ = writeln!(
            text,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {:.3} | {:.3} | {:.2} |",
            s.strategy,
            s.states,
            s.median_rotation_deg,
            100.0 * s.median_translation,
            100.0 * s.median_rigid_rms,
            100.0 * s.median_residual_rms,
            100.0 * s.max_residual_rms,
            100.0 * s.pc_spread
        );
    }
    text
}
