//! One measure of a scene: what each integrator gave, how far apart, and
//! the bound it is held to.

use glam::Vec3;
use serde::Serialize;

use crate::analysis::chamfer::chamfer_distance;

/// How a measure's gap is taken and bounded.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", content = "limit", rename_all = "snake_case")]
pub enum Bound {
    /// |candidate / reference - 1| at most this fraction.
    Relative(f64),
    /// The candidate's value (a distance between the two integrators'
    /// particles, over the object's extent) at most this fraction.
    OfExtent(f64),
    /// The two values equal (verdicts: 1 success, 0 failure).
    Equal,
}

/// One measure, both integrators' values and the verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Measure {
    /// What is measured.
    pub name: String,
    /// The candidate integrator's value (for `OfExtent`: the distance itself, metres).
    pub candidate: f64,
    /// The reference integrator's value (for `OfExtent`: the object's extent, metres).
    pub reference: f64,
    /// The gap the bound applies to.
    pub gap: f64,
    /// The bound.
    pub bound: Bound,
    /// Whether the gap is within the bound.
    pub within: bool,
}

impl Measure {
    /// A measure of two values compared by `bound`.
    pub fn new(name: impl Into<String>, candidate: f64, reference: f64, bound: Bound) -> Self {
        let gap = match bound {
            Bound::Relative(_) if reference == 0.0 => (candidate != 0.0) as u8 as f64,
            Bound::Relative(_) => (candidate / reference - 1.0).abs(),
            Bound::OfExtent(_) => candidate / reference,
            Bound::Equal => (candidate != reference) as u8 as f64,
        };
        let within = match bound {
            Bound::Relative(limit) | Bound::OfExtent(limit) => gap <= limit,
            Bound::Equal => gap == 0.0,
        };
        Self {
            name: name.into(),
            candidate,
            reference,
            gap,
            bound,
            within: within && gap.is_finite(),
        }
    }

    /// A distance between the two integrators' particles (metres) against the
    /// object's `extent`, at most `limit` of it.
    pub fn of_extent(name: impl Into<String>, distance: f64, extent: f64, limit: f64) -> Self {
        Self::new(name, distance, extent, Bound::OfExtent(limit))
    }
}

/// The largest Chamfer distance between paired point sets (metres).
pub fn worst_chamfer(candidate: &[Vec<Vec3>], reference: &[Vec<Vec3>]) -> f64 {
    candidate
        .iter()
        .zip(reference)
        .map(|(c, r)| chamfer_distance(c, r) as f64)
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_and_verdicts() {
        let m = Measure::new("strain", 0.53, 0.10, Bound::Relative(0.25));
        assert!((m.gap - 4.3).abs() < 1e-9 && !m.within);
        let m = Measure::new("reach", 0.199, 0.2, Bound::Relative(0.02));
        assert!(m.within);
        let m = Measure::of_extent("chamfer", 0.01, 0.5, 0.03);
        assert!((m.gap - 0.02).abs() < 1e-12 && m.within);
        assert!(!Measure::new("verdict", 1.0, 0.0, Bound::Equal).within);
        assert!(Measure::new("verdict", 1.0, 1.0, Bound::Equal).within);
        assert!(!Measure::new("nan", f64::NAN, 1.0, Bound::Relative(0.1)).within);
    }
}
