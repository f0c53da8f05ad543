//! Random scenes for the renderer's tests and benchmarks: anisotropic
//! Gaussians in a box about the origin, randomly turned, of random opacity
//! and SH colour, smaller the more there are.

use glam::{EulerRot, Quat, Vec3};
use rand::{RngExt, SeedableRng, rngs::StdRng};

use crate::gaussians::Gaussians;

/// `n` Gaussians of SH degree `degree` from `seed`, in the box of half
/// sides `half` about the origin.
pub fn scene(n: usize, degree: usize, half: Vec3, seed: u64) -> Gaussians {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut g = Gaussians::new(degree);
    // About a thousand Gaussians of 8 cm fill the box; more are smaller.
    let size = 0.08 / (n.max(1) as f32 / 1000.0).cbrt();
    let mut coordinate = |h: f32| rng.random_range(-h..=h);
    let positions: Vec<Vec3> = (0..n)
        .map(|_| Vec3::new(coordinate(half.x), coordinate(half.y), coordinate(half.z)))
        .collect();
    for position in positions {
        let scale = Vec3::new(
            rng.random_range(0.05..1.0) * size,
            rng.random_range(0.05..1.0) * size,
            rng.random_range(0.01..0.3) * size,
        );
        let rotation = Quat::from_euler(
            EulerRot::ZYX,
            rng.random_range(0.0..6.3),
            rng.random_range(0.0..6.3),
            rng.random_range(0.0..6.3),
        );
        let sh: Vec<f32> = (0..g.sh_stride())
            .map(|j| rng.random_range(-1.0..1.0) * if j < 3 { 1.5 } else { 0.3 })
            .collect();
        g.push(position, scale, rotation, rng.random_range(0.02..1.0), &sh);
    }
    g
}
