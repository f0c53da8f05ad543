//! Procedural textures for the bundled splat assets: each surface's colour
//! at a point, from its flat colour and a smooth value noise, so that the
//! Gaussians covering it are not all one colour (the table has a grain, the
//! floor tiles, the walls a faint mottle).

use glam::Vec3;

use super::geometry::Surface;

/// Everything the generated scene is made of.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Material {
    /// A box of the scene's geometry.
    Solid(Surface),
    /// The floor under the table.
    Floor,
    /// The room's walls.
    Wall,
}

/// A lattice hash in 0..1.
fn hash(x: i32, y: i32, z: i32) -> f32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ (z as u32).wrapping_mul(0xcb1a_b31f);
    h ^= h >> 13;
    h = h.wrapping_mul(0x5bd1_e995);
    h ^= h >> 15;
    (h & 0x00ff_ffff) as f32 / 0x0100_0000 as f32
}

/// Trilinear value noise in 0..1 with features `cell` metres apart.
pub fn noise(p: Vec3, cell: f32) -> f32 {
    let q = p / cell;
    let base = q.floor();
    let f = q - base;
    let s = f * f * (Vec3::splat(3.0) - 2.0 * f);
    let (x, y, z) = (base.x as i32, base.y as i32, base.z as i32);
    let mut total = 0.0;
    for corner in 0..8 {
        let (dx, dy, dz) = (corner & 1, (corner >> 1) & 1, (corner >> 2) & 1);
        let w = (if dx == 1 { s.x } else { 1.0 - s.x })
            * (if dy == 1 { s.y } else { 1.0 - s.y })
            * (if dz == 1 { s.z } else { 1.0 - s.z });
        total += w * hash(x + dx, y + dy, z + dz);
    }
    total
}

fn scaled(colour: [f32; 3], k: f32) -> [f32; 3] {
    colour.map(|c| (c * k).clamp(0.0, 1.0))
}

/// The colour of `material` at point `p` (of the frame it is covered in).
pub fn colour(material: Material, p: Vec3) -> [f32; 3] {
    match material {
        Material::Solid(Surface::Table) => {
            let base = Surface::Table.colour();
            // Grain along x, rings bent by the noise.
            let rings = (p.y * 90.0 + 6.0 * noise(p, 0.12)).sin();
            scaled(base, 0.93 + 0.05 * rings + 0.08 * (noise(p, 0.02) - 0.5))
        }
        Material::Floor => {
            let odd = ((p.x / 0.5).floor() as i64 + (p.y / 0.5).floor() as i64).rem_euclid(2) == 1;
            let tile = if odd { 0.86 } else { 1.0 };
            scaled([0.5, 0.5, 0.52], tile * (0.92 + 0.16 * noise(p, 0.1)))
        }
        Material::Wall => scaled([0.86, 0.85, 0.81], 0.95 + 0.08 * noise(p, 0.4)),
        Material::Solid(surface) => scaled(surface.colour(), 0.96 + 0.08 * noise(p, 0.01)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_noise_is_smooth_and_in_range() {
        for k in 0..500 {
            let p = Vec3::new(k as f32 * 0.013, -(k as f32) * 0.007, 0.3);
            let n = noise(p, 0.05);
            assert!((0.0..=1.0).contains(&n), "{n}");
            let near = noise(p + Vec3::splat(1e-4), 0.05);
            assert!((n - near).abs() < 0.02, "{n} {near}");
        }
        assert_ne!(noise(Vec3::ZERO, 0.05), noise(Vec3::splat(0.5), 0.05));
    }
}
