//! Success by how far a state lies from the source demonstration's state:
//! the horizontal shift of the object's centroid, counted in bins per row
//! and suite, beside the same distance for each row's training states. It
//! shows whether a policy fails where its training data never went.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use super::table::Table;
use super::{ExperimentError, io_error};
use crate::analysis::coverage::median;
use crate::pipeline::state_index::{SOURCE_FILE, read_written};
use crate::sim::particle_file::read_particles;

/// Upper edges of the distance bins (metres); the last bin has no upper edge.
pub const BIN_EDGES_M: [f64; 3] = [0.03, 0.06, 0.09];

/// Successes and episodes in one distance bin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BinCount {
    /// Successful episodes.
    pub successes: u64,
    /// Episodes.
    pub n: u64,
}

/// How far a set of states lies from the source.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// States per bin of [`BIN_EDGES_M`].
    pub states: Vec<u64>,
    /// Median distance (metres); none for no states.
    pub median_m: Option<f64>,
    /// Largest distance (metres); none for no states.
    pub max_m: Option<f64>,
}

/// The horizontal (x, y) distance between the centroids of `a` and `b`.
pub fn centroid_shift(a: &[Vec3], b: &[Vec3]) -> f64 {
    let centroid = |p: &[Vec3]| {
        let sum = p.iter().fold([0.0f64; 2], |s, v| {
            [s[0] + f64::from(v.x), s[1] + f64::from(v.y)]
        });
        let n = p.len().max(1) as f64;
        [sum[0] / n, sum[1] / n]
    };
    let (ca, cb) = (centroid(a), centroid(b));
    (ca[0] - cb[0]).hypot(ca[1] - cb[1])
}

/// The bin of distance `d` (metres).
fn bin_of(d: f64) -> usize {
    BIN_EDGES_M.iter().take_while(|&&edge| d >= edge).count()
}

/// Each written state of states folder `dir` (an `index.jsonl`, its state
/// files and `source.npy`) by index, with its distance from the source;
/// empty when the folder holds no states.
pub fn state_shifts(dir: &Path) -> Result<BTreeMap<u64, f64>, ExperimentError> {
    let entries = match read_written(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(BTreeMap::new()),
        Err(e) => return Err(io_error(&dir.join("index.jsonl"))(e)),
    };
    if entries.is_empty() {
        return Ok(BTreeMap::new());
    }
    let read = |file: &Path| read_particles(file).map_err(io_error(file));
    let source = read(&dir.join(SOURCE_FILE))?;
    let mut shifts = BTreeMap::new();
    for (index, entry) in entries {
        let file = dir.join(entry.file.unwrap_or_default());
        shifts.insert(index, centroid_shift(&read(&file)?, &source));
    }
    Ok(shifts)
}

/// The bins, median and largest of `shifts`.
pub fn spread(shifts: &BTreeMap<u64, f64>) -> Spread {
    let mut states = vec![0; BIN_EDGES_M.len() + 1];
    for &d in shifts.values() {
        states[bin_of(d)] += 1;
    }
    let values: Vec<f64> = shifts.values().copied().collect();
    let max_m = values.iter().copied().reduce(f64::max);
    Spread {
        states,
        median_m: max_m.map(|_| median(values)),
        max_m,
    }
}

/// The `episodes` (lines of an `episodes.jsonl`) counted per bin of their
/// state's distance in `shifts`; episodes of states not in `shifts` are
/// left out.
pub fn by_distance(episodes: &[serde_json::Value], shifts: &BTreeMap<u64, f64>) -> Vec<BinCount> {
    let mut bins = vec![BinCount::default(); BIN_EDGES_M.len() + 1];
    for episode in episodes {
        let Some(d) = episode["state"].as_u64().and_then(|s| shifts.get(&s)) else {
            continue;
        };
        let bin = &mut bins[bin_of(*d)];
        bin.n += 1;
        bin.successes += u64::from(episode["success"].as_bool() == Some(true));
    }
    bins
}

/// A bin's heading, in centimetres.
fn bin_name(bin: usize) -> String {
    let edge = |b: usize| format!("{:.0}", 100.0 * BIN_EDGES_M[b]);
    match bin {
        0 => format!("< {} cm", edge(0)),
        b if b == BIN_EDGES_M.len() => format!(">= {} cm", edge(b - 1)),
        b => format!("{}-{} cm", edge(b - 1), edge(b)),
    }
}

/// A distance in centimetres, or `-`.
fn cm(m: Option<f64>) -> String {
    m.map_or("-".into(), |m| format!("{:.1} cm", 100.0 * m))
}

/// The Markdown section of `table`: per suite with states, each evaluated
/// row's successes per distance bin, and its training states' distances.
pub fn markdown(table: &Table) -> String {
    let mut md = String::from(
        "## Success by the state's distance from the source\n\nDistance: the horizontal shift of the object's centroid from the source demonstration's state. Training states: median (largest) distance of the row's training demonstrations' states.\n",
    );
    for size in &table.suites {
        if !has_states(&size.distances) {
            continue;
        }
        let states = &size.distances.states;
        let _ = write!(
            md,
            "\n### {} (median {}, largest {})\n\n| row | training states |",
            size.suite.name(),
            cm(size.distances.median_m),
            cm(size.distances.max_m)
        );
        for (bin, n) in states.iter().enumerate() {
            let _ = write!(md, " {} ({n} states) |", bin_name(bin));
        }
        md.push_str("\n|---|---|");
        md.push_str(&"---|".repeat(states.len()));
        md.push('\n');
        for row in &table.rows {
            let Some(cell) = row.cells.get(&size.suite) else {
                continue;
            };
            let training = match &row.training {
                Some(t) if t.states_perturbed == 0 => "the source (0 cm)".into(),
                Some(t) => format!("{} ({})", cm(t.distances.median_m), cm(t.distances.max_m)),
                None => "-".into(),
            };
            let _ = write!(md, "| {} | {training} |", row.label);
            for bin in &cell.by_distance {
                let _ = write!(md, " {} of {} |", bin.successes, bin.n);
            }
            md.push('\n');
        }
    }
    md
}

/// Whether `spread` counts any state.
fn has_states(spread: &Spread) -> bool {
    spread.states.iter().any(|&n| n > 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::npy::write_f32;

    fn points(dx: f32, dy: f32) -> Vec<Vec3> {
        (0..5)
            .map(|i| Vec3::new(0.1 * i as f32 + dx, dy, 0.01 * i as f32))
            .collect()
    }

    fn write_points(path: &Path, p: &[Vec3]) {
        let flat: Vec<f32> = p.iter().flat_map(|v| v.to_array()).collect();
        write_f32(path, &[p.len() as u64, 3], &flat).unwrap();
    }

    #[test]
    fn the_shift_is_horizontal_and_binned_at_the_edges() {
        let source = points(0.0, 0.0);
        let lifted: Vec<Vec3> = source.iter().map(|p| *p + Vec3::Z).collect();
        assert_eq!(
            centroid_shift(&lifted, &source),
            0.0,
            "height is not distance"
        );
        let d = centroid_shift(&points(0.03, 0.04), &source);
        assert!((d - 0.05).abs() < 1e-6, "{d}");
        assert_eq!(
            [0.0, 0.0299, 0.03, 0.059, 0.06, 0.09, 1.0].map(bin_of),
            [0, 0, 1, 1, 2, 3, 3]
        );
        assert_eq!(bin_name(0), "< 3 cm");
        assert_eq!(bin_name(2), "6-9 cm");
        assert_eq!(bin_name(3), ">= 9 cm");
    }

    #[test]
    fn episodes_are_counted_in_their_state_s_bin() {
        let dir = tempfile::tempdir().unwrap();
        write_points(&dir.path().join(SOURCE_FILE), &points(0.0, 0.0));
        let mut index = String::new();
        // States 0, 1 and 3 at 1, 4 and 12 cm; state 2 failed and has no file.
        for (i, dx) in [(0u64, 0.01f32), (1, 0.04), (3, 0.12)] {
            let file = format!("state_{i:06}.npy");
            write_points(&dir.path().join(&file), &points(dx, 0.0));
            index.push_str(&format!(
                "{{\"index\":{i},\"seed\":{i},\"strategy\":\"s\",\"plugin\":{{\"name\":\"p\",\"version\":\"0\"}},\"parameters\":{{}},\"file\":\"{file}\",\"wall_time_s\":0.0}}\n"
            ));
        }
        index.push_str("{\"index\":2,\"seed\":2,\"strategy\":\"s\",\"plugin\":{\"name\":\"p\",\"version\":\"0\"},\"parameters\":{},\"wall_time_s\":0.0,\"error\":\"x\"}\n");
        std::fs::write(dir.path().join("index.jsonl"), index).unwrap();
        let shifts = state_shifts(dir.path()).unwrap();
        assert_eq!(shifts.keys().copied().collect::<Vec<_>>(), [0, 1, 3]);
        let s = spread(&shifts);
        assert_eq!(s.states, [1, 1, 0, 1]);
        assert!((s.median_m.unwrap() - 0.04).abs() < 1e-6);
        assert!((s.max_m.unwrap() - 0.12).abs() < 1e-6);
        let episodes = [(0, true), (1, false), (3, true), (2, true)]
            .map(|(state, success)| serde_json::json!({"state": state, "success": success}));
        let bins = by_distance(&episodes, &shifts);
        let pairs: Vec<(u64, u64)> = bins.iter().map(|b| (b.successes, b.n)).collect();
        assert_eq!(pairs, [(1, 1), (0, 1), (0, 0), (1, 1)]);
        // A folder without states has no distances.
        let empty = tempfile::tempdir().unwrap();
        assert!(state_shifts(empty.path()).unwrap().is_empty());
        assert!(!has_states(&spread(&BTreeMap::new())));
    }
}
