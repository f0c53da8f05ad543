//! SMG*: the source state moved rigidly to one point of a uniform grid of
//! x and y translations and yaw turns about its centroid (the paper's 10 x
//! 10 x 10 points over +-0.20 m and +-60 degrees). State `index` takes grid
//! point `index` (modulo the grid's size), x fastest. The host then settles it.

use deformgen_ipc_schemas::export_perturb_plugin;
use deformgen_ipc_schemas::plugin::author::{Perturb, PerturbInput, Perturbation};
use serde::Deserialize;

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
}

impl Default for Grid {
    fn default() -> Self {
        Self {
            x_range: 0.20,
            y_range: 0.20,
            yaw_range_deg: 60.0,
            points: [10, 10, 10],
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
        Ok((
            spread(k % nx, nx, self.x_range),
            spread((k / nx) % ny, ny, self.y_range),
            spread(k / (nx * ny), nyaw, self.yaw_range_deg).to_radians(),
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

    #[test]
    fn grid_points_cover_the_ranges_x_fastest() {
        let grid = Grid::default();
        assert_eq!(grid.point(0).unwrap(), (-0.2, -0.2, -60f32.to_radians()));
        let (x, y, _) = grid.point(9).unwrap();
        assert!((x - 0.2).abs() < 1e-6 && (y + 0.2).abs() < 1e-6);
        let (_, y, yaw) = grid.point(999).unwrap();
        assert!((y - 0.2).abs() < 1e-6 && (yaw - 60f32.to_radians()).abs() < 1e-6);
        assert_eq!(grid.point(1000).unwrap(), grid.point(0).unwrap());
    }
}
