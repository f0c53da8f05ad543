//! Random scenes for the renderer's tests and benchmarks: a translucent
//! cloud (anisotropic Gaussians in a box about the origin, randomly turned,
//! of random opacity and SH colour, smaller the more there are), and a
//! shell (flat, mostly opaque Gaussians covering a sphere, as a scan's
//! surfaces do).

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

/// `n` flat, mostly opaque Gaussians of SH degree `degree` from `seed`
/// on a sphere of `radius` about the origin, each lying in the surface
/// (its thin axis along the normal) and sized to tile it about twice over:
/// the layout a scan's surfaces have.
pub fn shell(n: usize, degree: usize, radius: f32, seed: u64) -> Gaussians {
    let mut rng = StdRng::seed_from_u64(seed);
    let mut g = Gaussians::new(degree);
    // A disc of radius 2 sigma per Gaussian covers the sphere twice.
    let sigma = (2.0 * 4.0 * std::f32::consts::PI * radius * radius / n.max(1) as f32).sqrt()
        / (2.0 * std::f32::consts::PI.sqrt());
    for _ in 0..n {
        let normal = loop {
            let v = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let length = v.length();
            if length > 0.1 && length <= 1.0 {
                break v / length;
            }
        };
        // The Gaussian's z axis along the normal, turned about it at random.
        let spin = Quat::from_axis_angle(normal, rng.random_range(0.0..6.3));
        let rotation = spin * Quat::from_rotation_arc(Vec3::Z, normal);
        let scale = Vec3::new(
            sigma * rng.random_range(0.7..1.3),
            sigma * rng.random_range(0.7..1.3),
            sigma * 0.05,
        );
        let sh: Vec<f32> = (0..g.sh_stride())
            .map(|j| rng.random_range(-1.0..1.0) * if j < 3 { 1.0 } else { 0.1 })
            .collect();
        g.push(
            normal * radius,
            scale,
            rotation,
            rng.random_range(0.6..1.0),
            &sh,
        );
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shell_lies_on_its_sphere_with_each_gaussian_flat_along_the_normal() {
        let g = shell(500, 1, 0.6, 2);
        assert_eq!(g.len(), 500);
        for i in 0..g.len() {
            let p = g.positions[i];
            assert!((p.length() - 0.6).abs() < 1e-5);
            // The thin axis (z, scale 0.05 sigma) along the normal.
            let thin = g.rotations[i] * Vec3::Z;
            assert!(thin.dot(p.normalize()).abs() > 1.0 - 1e-4);
            assert!(g.scales[i].z < 0.1 * g.scales[i].x.min(g.scales[i].y));
        }
        assert_eq!(
            scene(10, 3, Vec3::ONE, 4),
            scene(10, 3, Vec3::ONE, 4),
            "seeded"
        );
    }
}
