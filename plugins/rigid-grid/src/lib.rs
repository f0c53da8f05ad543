//! SMG*: the source state moved rigidly to one point of a uniform grid of
//! x and y translations and yaw turns about its centroid (the paper's 10 x
//! 10 x 10 points over +-0.20 m and +-60 degrees). State `index` takes the
//! `index`-th grid point (modulo the grid's size) of the strategy's
//! `order`: `spread` (the default: a fixed shuffle of the grid, so that the
//! first N states are spread over all of it), `released` (the released
//! code's enumeration, yaw fastest, then y, then x) or `x-fastest`. The
//! orders differ only for runs of fewer states than grid points. The host
//! then settles the state.

use deformgen_ipc_schemas::export_perturb_plugin;
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use serde::Deserialize;

/// The seed of the `spread` order's shuffle: fixed, so every run and every
/// state of a run read the same order.
const SPREAD_SEED: u64 = 0x005e_ed0f_9e1d;

/// The order in which states take the grid's points.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum Order {
    /// A fixed shuffle of the grid: any first N states are spread over it.
    #[default]
    Spread,
    /// The released code's: yaw fastest, then y, then x.
    Released,
    /// x fastest, then y, then yaw.
    XFastest,
}

/// The grid.
#[derive(Debug, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Grid {
    /// Translations span +-this along x (metres).
    x_range: f32,
    /// Translations span +-this along y (metres).
    y_range: f32,
    /// Turns span +-this (degrees).
    yaw_range_deg: f32,
    /// Grid points along x, y and yaw.
    points: [usize; 3],
    /// The order in which states take the points.
    order: Order,
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            x_range: 0.20,
            y_range: 0.20,
            yaw_range_deg: 60.0,
            points: [10, 10, 10],
            order: Order::Spread,
        }
    }
}

/// Value `k` of `n` spread evenly over [-range, range] (0 when n is 1).
fn spread(k: usize, n: usize, range: f32) -> f32 {
    if n < 2 {
        0.0
    } else {
        -range + 2.0 * range * k as f32 / (n - 1) as f32
    }
}

impl Grid {
    /// The translation and turn (radians) of grid point `index`.
    fn point(&self, index: u64) -> Result<(f32, f32, f32), String> {
        let [nx, ny, nyaw] = self.points;
        let total = (nx * ny * nyaw) as u64;
        if total == 0 {
            return Err("strategy.points must all be at least 1".into());
        }
        let k = (index % total) as usize;
        let (ix, iy, iyaw) = match self.order {
            Order::XFastest => (k % nx, (k / nx) % ny, k / (nx * ny)),
            Order::Released => (k / (ny * nyaw), (k / nyaw) % ny, k % nyaw),
            Order::Spread => {
                let mut shuffled: Vec<usize> = (0..nx * ny * nyaw).collect();
                shuffled.shuffle(&mut StdRng::seed_from_u64(SPREAD_SEED));
                let j = shuffled[k];
                (j % nx, (j / nx) % ny, j / (nx * ny))
            }
        };
        Ok((
            spread(ix, nx, self.x_range),
            spread(iy, ny, self.y_range),
            spread(iyaw, nyaw, self.yaw_range_deg).to_radians(),
        ))
    }
}

/// The plugin.
#[derive(Default)]
pub struct RigidGrid;

impl Perturb for RigidGrid {
    const NAME: &'static str = "rigid-grid";
    const VERSION: &'static str = env!("CARGO_PKG_VERSION");

    fn perturb(
        &self,
        input: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<Perturbation, String> {
        let (dx, dy, yaw) = input.strategy::<Grid>()?.point(input.index)?;
        let n = input.positions.len().max(1) as f32;
        let (cx, cy) = input
            .positions
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p[0] / n, y + p[1] / n));
        let (sin, cos) = yaw.sin_cos();
        for (o, p) in out.iter_mut().zip(input.positions) {
            let (x, y) = (p[0] - cx, p[1] - cy);
            *o = [
                cx + dx + cos * x - sin * y,
                cy + dy + sin * x + cos * y,
                p[2],
            ];
        }
        Ok(Perturbation::Edited)
    }
}

export_perturb_plugin!(RigidGrid);

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(order: Order) -> Grid {
        Grid {
            order,
            ..Grid::default()
        }
    }

    #[test]
    fn grid_points_cover_the_ranges_x_fastest() {
        let grid = grid(Order::XFastest);
        assert_eq!(grid.point(0).unwrap(), (-0.2, -0.2, -60f32.to_radians()));
        let (x, y, _) = grid.point(9).unwrap();
        assert!((x - 0.2).abs() < 1e-6 && (y + 0.2).abs() < 1e-6);
        let (_, y, yaw) = grid.point(999).unwrap();
        assert!((y - 0.2).abs() < 1e-6 && (yaw - 60f32.to_radians()).abs() < 1e-6);
        assert_eq!(grid.point(1000).unwrap(), grid.point(0).unwrap());
    }

    #[test]
    fn the_released_order_turns_yaw_fastest() {
        let grid = grid(Order::Released);
        assert_eq!(grid.point(0).unwrap(), (-0.2, -0.2, -60f32.to_radians()));
        let (x, y, yaw) = grid.point(9).unwrap();
        assert!((x + 0.2).abs() < 1e-6 && (y + 0.2).abs() < 1e-6);
        assert!((yaw - 60f32.to_radians()).abs() < 1e-6);
        let (x, y, _) = grid.point(10).unwrap();
        assert!((x + 0.2).abs() < 1e-6 && (y + 0.2 - 0.4 / 9.0).abs() < 1e-6);
    }

    /// Distinct values of one coordinate among the first `n` points.
    fn distinct(grid: &Grid, n: u64, axis: usize) -> usize {
        let mut seen: Vec<i64> = (0..n)
            .map(|i| {
                let p = grid.point(i).unwrap();
                ([p.0, p.1, p.2][axis] * 1e4).round() as i64
            })
            .collect();
        seen.sort_unstable();
        seen.dedup();
        seen.len()
    }

    #[test]
    fn the_spread_order_covers_every_axis_from_few_states_and_every_point_once() {
        let spread = grid(Order::Spread);
        for axis in 0..3 {
            assert_eq!(distinct(&spread, 80, axis), 10, "axis {axis}");
        }
        // The x-fastest order's first 80 states all share one yaw.
        assert_eq!(distinct(&grid(Order::XFastest), 80, 2), 1);
        let mut all: Vec<(i64, i64, i64)> = (0..1000)
            .map(|i| {
                let p = spread.point(i).unwrap();
                let q = |v: f32| (v * 1e4).round() as i64;
                (q(p.0), q(p.1), q(p.2))
            })
            .collect();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), 1000);
    }
}
