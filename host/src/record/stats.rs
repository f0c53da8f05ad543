//! Feature statistics as LeRobot stores them: per dimension (or per image
//! channel, in [0, 1]) min, max, mean, std, count and the 1, 10, 50, 90 and
//! 99 % quantiles; and their aggregation over episodes (counts weight the
//! means, variances pool, quantiles average by count, as LeRobot does).

use serde::{Deserialize, Serialize};

/// The quantiles stored, with their names.
pub const QUANTILES: [(&str, f64); 5] = [
    ("q01", 0.01),
    ("q10", 0.10),
    ("q50", 0.50),
    ("q90", 0.90),
    ("q99", 0.99),
];

/// Statistics of one feature, one entry per dimension.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeatureStats {
    /// Smallest value.
    pub min: Vec<f64>,
    /// Largest value.
    pub max: Vec<f64>,
    /// Mean.
    pub mean: Vec<f64>,
    /// Standard deviation (population).
    pub std: Vec<f64>,
    /// Values per dimension.
    pub count: u64,
    /// The quantiles of [`QUANTILES`], in order, each per dimension.
    pub quantiles: Vec<Vec<f64>>,
}

/// The `q` quantile of `sorted` (ascending), interpolated linearly; 0 when empty.
pub(crate) fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let at = q * (sorted.len() - 1) as f64;
    let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
    sorted[lo] + (sorted[hi] - sorted[lo]) * (at - lo as f64)
}

impl FeatureStats {
    /// Statistics of `columns` (one vector of values per dimension, all of one length).
    pub fn of_columns(columns: Vec<Vec<f64>>) -> Self {
        let count = columns.first().map_or(0, Vec::len) as u64;
        let mut stats = Self {
            min: Vec::new(),
            max: Vec::new(),
            mean: Vec::new(),
            std: Vec::new(),
            count,
            quantiles: vec![Vec::new(); QUANTILES.len()],
        };
        for mut column in columns {
            column.sort_by(f64::total_cmp);
            let n = column.len().max(1) as f64;
            let mean = column.iter().sum::<f64>() / n;
            let var = column.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n;
            stats.min.push(column.first().copied().unwrap_or(0.0));
            stats.max.push(column.last().copied().unwrap_or(0.0));
            stats.mean.push(mean);
            stats.std.push(var.sqrt());
            for (k, (_, q)) in QUANTILES.iter().enumerate() {
                stats.quantiles[k].push(quantile(&column, *q));
            }
        }
        stats
    }

    /// Statistics of the rows of a T x D table.
    pub fn of_rows<const D: usize>(rows: &[[f32; D]]) -> Self {
        Self::of_flat_rows(rows.as_flattened(), D)
    }

    /// Statistics of a T x `dim` table stored row after row in `values`.
    pub fn of_flat_rows(values: &[f32], dim: usize) -> Self {
        Self::of_columns(
            (0..dim)
                .map(|d| {
                    values
                        .iter()
                        .skip(d)
                        .step_by(dim)
                        .map(|&v| v as f64)
                        .collect()
                })
                .collect(),
        )
    }

    /// The statistics of several episodes' together.
    pub fn aggregate(parts: &[&FeatureStats]) -> Option<Self> {
        let first = parts.first()?;
        let dims = first.mean.len();
        let total: u64 = parts.iter().map(|p| p.count).sum();
        let weight = |p: &FeatureStats| p.count as f64 / total.max(1) as f64;
        let mut out = Self {
            min: vec![f64::INFINITY; dims],
            max: vec![f64::NEG_INFINITY; dims],
            mean: vec![0.0; dims],
            std: vec![0.0; dims],
            count: total,
            quantiles: vec![vec![0.0; dims]; QUANTILES.len()],
        };
        for p in parts {
            let w = weight(p);
            for d in 0..dims {
                out.min[d] = out.min[d].min(p.min[d]);
                out.max[d] = out.max[d].max(p.max[d]);
                out.mean[d] += w * p.mean[d];
                for (k, q) in p.quantiles.iter().enumerate() {
                    out.quantiles[k][d] += w * q[d];
                }
            }
        }
        for d in 0..dims {
            let second_moment: f64 = parts
                .iter()
                .map(|p| weight(p) * (p.std[d] * p.std[d] + p.mean[d] * p.mean[d]))
                .sum();
            out.std[d] = (second_moment - out.mean[d] * out.mean[d]).max(0.0).sqrt();
        }
        Some(out)
    }

    /// Every statistic but the count, with LeRobot's names, in its order.
    pub fn named(&self) -> Vec<(&'static str, &[f64])> {
        let mut out: Vec<(&'static str, &[f64])> = vec![
            ("min", &self.min),
            ("max", &self.max),
            ("mean", &self.mean),
            ("std", &self.std),
        ];
        out.extend(
            QUANTILES
                .iter()
                .zip(&self.quantiles)
                .map(|((n, _), q)| (*n, q.as_slice())),
        );
        out
    }

    /// The statistics as LeRobot's JSON: each stat a list per dimension, or
    /// for images `(3, 1, 1)` nested lists; `count` a one-element list.
    pub fn to_json(&self, image: bool) -> serde_json::Value {
        let shape = |v: &[f64]| -> serde_json::Value {
            if image {
                v.iter().map(|x| serde_json::json!([[x]])).collect()
            } else {
                serde_json::json!(v)
            }
        };
        let mut map = serde_json::Map::new();
        for (name, values) in self.named() {
            map.insert(name.into(), shape(values));
        }
        map.insert("count".into(), serde_json::json!([self.count]));
        serde_json::Value::Object(map)
    }
}

/// Collects image pixels for statistics: every `frame_stride`-th frame, every
/// `pixel_stride`-th pixel in each direction, per channel in [0, 1].
#[derive(Clone, Debug)]
pub struct ImageSampler {
    frame_stride: usize,
    pixel_stride: usize,
    frames_seen: usize,
    channels: [Vec<f64>; 3],
}

impl ImageSampler {
    /// A sampler taking one frame in `frame_stride` and one pixel in `pixel_stride`.
    pub fn new(frame_stride: usize, pixel_stride: usize) -> Self {
        Self {
            frame_stride: frame_stride.max(1),
            pixel_stride: pixel_stride.max(1),
            frames_seen: 0,
            channels: Default::default(),
        }
    }

    /// Looks at the next frame (`width` x `height` RGB bytes).
    pub fn add(&mut self, rgb: &[u8], width: usize, height: usize) {
        let take = self.frames_seen.is_multiple_of(self.frame_stride);
        self.frames_seen += 1;
        if !take {
            return;
        }
        for row in (0..height).step_by(self.pixel_stride) {
            for col in (0..width).step_by(self.pixel_stride) {
                let i = 3 * (row * width + col);
                for (c, channel) in self.channels.iter_mut().enumerate() {
                    channel.push(rgb[i + c] as f64 / 255.0);
                }
            }
        }
    }

    /// The statistics of what was seen.
    pub fn finish(self) -> FeatureStats {
        FeatureStats::of_columns(self.channels.into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_of_a_known_column_and_their_aggregate() {
        let a = FeatureStats::of_rows(&[[0.0f32], [1.0], [2.0], [3.0], [4.0]]);
        assert_eq!((a.min[0], a.max[0], a.mean[0], a.count), (0.0, 4.0, 2.0, 5));
        assert!((a.std[0] - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(a.quantiles[2][0], 2.0);
        assert!((a.quantiles[0][0] - 0.04).abs() < 1e-12);
        let b = FeatureStats::of_rows(&[[10.0f32]; 5]);
        let both = FeatureStats::aggregate(&[&a, &b]).expect("two parts");
        let exact = FeatureStats::of_rows(&[
            [0.0f32],
            [1.0],
            [2.0],
            [3.0],
            [4.0],
            [10.0],
            [10.0],
            [10.0],
            [10.0],
            [10.0],
        ]);
        assert_eq!(both.count, 10);
        assert!((both.mean[0] - exact.mean[0]).abs() < 1e-12);
        assert!((both.std[0] - exact.std[0]).abs() < 1e-12);
        assert_eq!((both.min[0], both.max[0]), (0.0, 10.0));
    }
}
