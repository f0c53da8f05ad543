//! Success by how far a state lies from the source demonstration's state,
//! in two measures: the horizontal shift of the object's centroid and the
//! angle of its best rigid turn. Each is counted in bins per row and suite,
//! beside the same measure of each row's training states. They show
//! whether a policy fails where its training data never went.

use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

use super::{ExperimentError, io_error};
use crate::analysis::coverage::median;
use crate::analysis::procrustes::split;
use crate::pipeline::state_index::{SOURCE_FILE, read_written};
use crate::sim::particle_file::read_particles;

/// A measure of a state against the source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Measure {
    /// The horizontal (x, y) shift of the centroid (metres).
    Shift,
    /// The angle of the best rigid rotation (Kabsch over all particles)
    /// carrying the source onto the state (degrees).
    Turn,
}

impl Measure {
    /// Both, in the table's order.
    pub const ALL: [Self; 2] = [Self::Shift, Self::Turn];

    /// Upper edges of the bins, in the measure's unit; the last bin has no upper edge.
    fn edges(self) -> &'static [f64] {
        match self {
            Self::Shift => &[0.03, 0.06, 0.09, 0.15],
            Self::Turn => &[20.0, 45.0, 70.0],
        }
    }

    /// The measure of `m`.
    fn of(self, m: &Measured) -> f64 {
        match self {
            Self::Shift => m.shift_m,
            Self::Turn => m.turn_deg,
        }
    }

    /// A value's number in the unit the table shows, and that unit.
    fn shown(self, value: f64) -> (f64, &'static str) {
        match self {
            Self::Shift => (100.0 * value, "cm"),
            Self::Turn => (value, "deg"),
        }
    }

    /// A value as the table shows it, or `-`.
    pub fn show(self, value: Option<f64>) -> String {
        value.map_or("-".into(), |v| {
            let (v, unit) = self.shown(v);
            format!("{v:.1} {unit}")
        })
    }

    /// The bin of `value`.
    fn bin_of(self, value: f64) -> usize {
        self.edges()
            .iter()
            .take_while(|&&edge| value >= edge)
            .count()
    }

    /// A bin's heading.
    pub fn bin_name(self, bin: usize) -> String {
        let edges = self.edges();
        let (_, unit) = self.shown(0.0);
        let edge = |b: usize| format!("{:.0}", self.shown(edges[b]).0);
        match bin {
            0 => format!("< {} {unit}", edge(0)),
            b if b == edges.len() => format!(">= {} {unit}", edge(b - 1)),
            b => format!("{}-{} {unit}", edge(b - 1), edge(b)),
        }
    }

    /// The Markdown section's heading and what it measures.
    pub fn section(self) -> &'static str {
        match self {
            Self::Shift => {
                "## Success by the state's distance from the source\n\nDistance: the horizontal shift of the object's centroid from the source demonstration's state. Training states: median (largest) distance of the row's training demonstrations' states.\n"
            }
            Self::Turn => {
                "## Success by the state's turn from the source\n\nTurn: the angle of the best rigid rotation (a least-squares fit over all particles) that carries the source demonstration's state onto the state. Training states: median (largest) turn of the row's training demonstrations' states.\n"
            }
        }
    }
}

/// A state's measures against the source.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    /// [`Measure::Shift`] (metres).
    pub shift_m: f64,
    /// [`Measure::Turn`] (degrees).
    pub turn_deg: f64,
}

/// Each measure's spread or bins.
pub type ByMeasure<T> = BTreeMap<Measure, T>;

/// Successes and episodes in one bin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BinCount {
    /// Successful episodes.
    pub successes: u64,
    /// Episodes.
    pub n: u64,
}

/// How far a set of states lies from the source, in one measure.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// States per bin.
    pub states: Vec<u64>,
    /// Median, in the measure's unit (metres, degrees); none for no states.
    pub median: Option<f64>,
    /// Largest, in the measure's unit; none for no states.
    pub max: Option<f64>,
}

impl Spread {
    /// Whether it counts any state.
    pub fn has_states(&self) -> bool {
        self.states.iter().any(|&n| n > 0)
    }
}

/// The horizontal (x, y) distance between the centroids of `a` and `b`.
fn centroid_shift(a: &[Vec3], b: &[Vec3]) -> f64 {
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

/// The measures of `state` against `source` (same particles, same order).
fn measure(state: &[Vec3], source: &[Vec3]) -> Measured {
    let arrays = |p: &[Vec3]| p.iter().map(|v| v.to_array()).collect::<Vec<_>>();
    Measured {
        shift_m: centroid_shift(state, source),
        turn_deg: split(&arrays(source), &arrays(state)).rotation_deg,
    }
}

/// Each written state of states folder `dir` (an `index.jsonl`, its state
/// files and `source.npy`) by index, with its measures against the source;
/// empty when the folder holds no states.
pub fn state_measures(dir: &Path) -> Result<BTreeMap<u64, Measured>, ExperimentError> {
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
    let mut measured = BTreeMap::new();
    for (index, entry) in entries {
        let file = dir.join(entry.file.unwrap_or_default());
        measured.insert(index, measure(&read(&file)?, &source));
    }
    Ok(measured)
}

/// The bins, median and largest of `states` in each measure.
pub fn spreads<'a>(states: impl IntoIterator<Item = &'a Measured> + Clone) -> ByMeasure<Spread> {
    Measure::ALL
        .into_iter()
        .map(|measure| {
            let values: Vec<f64> = states.clone().into_iter().map(|m| measure.of(m)).collect();
            let mut bins = vec![0; measure.edges().len() + 1];
            for &v in &values {
                bins[measure.bin_of(v)] += 1;
            }
            let max = values.iter().copied().reduce(f64::max);
            let spread = Spread {
                states: bins,
                median: max.map(|_| median(values)),
                max,
            };
            (measure, spread)
        })
        .collect()
}

/// The `episodes` (lines of an `episodes.jsonl`) counted per bin of each
/// measure of their state in `measured`; episodes of states not in
/// `measured` are left out.
pub fn by_bins(
    episodes: &[serde_json::Value],
    measured: &BTreeMap<u64, Measured>,
) -> ByMeasure<Vec<BinCount>> {
    Measure::ALL
        .into_iter()
        .map(|measure| {
            let mut bins = vec![BinCount::default(); measure.edges().len() + 1];
            for episode in episodes {
                let Some(m) = episode["state"].as_u64().and_then(|s| measured.get(&s)) else {
                    continue;
                };
                let bin = &mut bins[measure.bin_of(measure.of(m))];
                bin.n += 1;
                bin.successes += u64::from(episode["success"].as_bool() == Some(true));
            }
            (measure, bins)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::npy::write_f32;

    fn points(dx: f32, dy: f32) -> Vec<Vec3> {
        (0..5)
            .map(|i| {
                Vec3::new(
                    0.1 * i as f32 + dx,
                    dy + 0.05 * (i * i % 3) as f32,
                    0.01 * i as f32,
                )
            })
            .collect()
    }

    /// `p` turned by `deg` about the vertical through its centroid.
    fn turned(p: &[Vec3], deg: f32) -> Vec<Vec3> {
        let c = p.iter().copied().sum::<Vec3>() / p.len() as f32;
        let r = glam::Quat::from_rotation_z(deg.to_radians());
        p.iter().map(|v| c + r * (*v - c)).collect()
    }

    fn write_points(path: &Path, p: &[Vec3]) {
        let flat: Vec<f32> = p.iter().flat_map(|v| v.to_array()).collect();
        write_f32(path, &[p.len() as u64, 3], &flat).unwrap();
    }

    #[test]
    fn the_measures_are_a_horizontal_shift_and_a_turn_binned_at_the_edges() {
        let source = points(0.0, 0.0);
        let lifted: Vec<Vec3> = source.iter().map(|p| *p + Vec3::Z).collect();
        let m = measure(&lifted, &source);
        assert_eq!(m.shift_m, 0.0, "height is not distance");
        assert!(m.turn_deg.abs() < 1e-3, "a lift is no turn: {m:?}");
        let m = measure(&points(0.03, 0.04), &source);
        assert!((m.shift_m - 0.05).abs() < 1e-6, "{m:?}");
        let m = measure(&turned(&source, 40.0), &source);
        assert!(m.shift_m < 1e-6, "a turn about the centroid: {m:?}");
        assert!((m.turn_deg - 40.0).abs() < 1e-3, "{m:?}");
        let bins = |measure: Measure, values: [f64; 7]| values.map(|v| measure.bin_of(v));
        assert_eq!(
            bins(Measure::Shift, [0.0, 0.0299, 0.03, 0.059, 0.06, 0.09, 1.0]),
            [0, 0, 1, 1, 2, 3, 4]
        );
        assert_eq!(
            bins(Measure::Turn, [0.0, 19.9, 20.0, 44.0, 45.0, 70.0, 170.0]),
            [0, 0, 1, 1, 2, 3, 3]
        );
        assert_eq!(Measure::Shift.bin_name(0), "< 3 cm");
        assert_eq!(Measure::Shift.bin_name(2), "6-9 cm");
        assert_eq!(Measure::Shift.bin_name(3), "9-15 cm");
        assert_eq!(Measure::Shift.bin_name(4), ">= 15 cm");
        assert_eq!(Measure::Turn.bin_name(1), "20-45 deg");
        assert_eq!(Measure::Turn.show(Some(12.34)), "12.3 deg");
        assert_eq!(Measure::Shift.show(Some(0.0123)), "1.2 cm");
    }

    #[test]
    fn episodes_are_counted_in_their_state_s_bins() {
        let dir = tempfile::tempdir().unwrap();
        let source = points(0.0, 0.0);
        write_points(&dir.path().join(SOURCE_FILE), &source);
        let mut index = String::new();
        // States 0, 1 and 3 at 1, 4 and 12 cm, turned 0, 30 and 90 degrees;
        // state 2 failed and has no file.
        for (i, dx, deg) in [(0u64, 0.01f32, 0.0f32), (1, 0.04, 30.0), (3, 0.12, 90.0)] {
            let file = format!("state_{i:06}.npy");
            write_points(&dir.path().join(&file), &turned(&points(dx, 0.0), deg));
            index.push_str(&format!(
                "{{\"index\":{i},\"seed\":{i},\"strategy\":\"s\",\"plugin\":{{\"name\":\"p\",\"version\":\"0\"}},\"parameters\":{{}},\"file\":\"{file}\",\"wall_time_s\":0.0}}\n"
            ));
        }
        index.push_str("{\"index\":2,\"seed\":2,\"strategy\":\"s\",\"plugin\":{\"name\":\"p\",\"version\":\"0\"},\"parameters\":{},\"wall_time_s\":0.0,\"error\":\"x\"}\n");
        std::fs::write(dir.path().join("index.jsonl"), index).unwrap();
        let measured = state_measures(dir.path()).unwrap();
        assert_eq!(measured.keys().copied().collect::<Vec<_>>(), [0, 1, 3]);
        let s = spreads(measured.values());
        let shift = &s[&Measure::Shift];
        assert_eq!(shift.states, [1, 1, 0, 1, 0]);
        assert!((shift.median.unwrap() - 0.04).abs() < 1e-6);
        assert!((shift.max.unwrap() - 0.12).abs() < 1e-6);
        let turn = &s[&Measure::Turn];
        assert_eq!(turn.states, [1, 1, 0, 1]);
        assert!((turn.median.unwrap() - 30.0).abs() < 1e-3);
        assert!((turn.max.unwrap() - 90.0).abs() < 1e-3);
        let episodes = [(0, true), (1, false), (3, true), (2, true)]
            .map(|(state, success)| serde_json::json!({"state": state, "success": success}));
        let bins = by_bins(&episodes, &measured);
        // State 3 lies in the shift's fourth bin of five (9-15 cm), the turn's last of four.
        for (measure, last) in [(Measure::Shift, vec![(0, 0)]), (Measure::Turn, vec![])] {
            let pairs: Vec<(u64, u64)> =
                bins[&measure].iter().map(|b| (b.successes, b.n)).collect();
            let expected = [vec![(1, 1), (0, 1), (0, 0), (1, 1)], last].concat();
            assert_eq!(pairs, expected, "{measure:?}");
        }
        // A folder without states has no measures.
        let empty = tempfile::tempdir().unwrap();
        assert!(state_measures(empty.path()).unwrap().is_empty());
        let none = spreads(std::iter::empty::<&Measured>());
        assert!(Measure::ALL.iter().all(|m| !none[m].has_states()));
    }
}
