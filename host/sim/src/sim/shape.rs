//! Procedural object shapes: particle samplings of a rope, a cloth sheet and a
//! stuffed toy, placed by a pose. Shapes are described in task and object files.

use glam::{EulerRot, Quat, Vec3};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use thiserror::Error;

/// Why a shape could not be sampled.
#[derive(Debug, Error, PartialEq)]
pub enum ShapeError {
    /// A dimension is zero, negative or not finite.
    #[error("shape field `{field}` is {value}, but it must be finite and positive")]
    BadDimension {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The sampling would make too many particles.
    #[error(
        "the shape would have {count} particles, more than the limit of {limit}: raise `spacing`"
    )]
    TooManyParticles {
        /// Particles the sampling would make.
        count: usize,
        /// The limit.
        limit: usize,
    },
}

/// Most particles a procedural shape may have.
pub const MAX_PARTICLES: usize = 200_000;

/// A procedural shape, in its own frame (centred on the origin in x and y,
/// lowest point at z = 0).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A straight rope along x: a cylinder filled on a square lattice.
    Rope {
        /// Length (metres).
        length: f32,
        /// Radius (metres).
        radius: f32,
        /// Lattice spacing (metres).
        spacing: f32,
    },
    /// A flat rectangular sheet in the xy plane, one particle thick.
    Cloth {
        /// Extent along x (metres).
        width: f32,
        /// Extent along y (metres).
        depth: f32,
        /// Grid spacing (metres).
        spacing: f32,
    },
    /// A stuffed toy: an ellipsoid body, a head and four limbs, sampled in the
    /// volume and on the surface and thinned on a voxel grid.
    Toy {
        /// Overall length of the body ellipsoid (metres); the rest scales with it.
        size: f32,
        /// Voxel size of the thinning grid (metres).
        spacing: f32,
    },
}

/// Where a shape is placed: translation, then rotation about x, y, z (degrees).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Placement {
    /// Position of the shape's origin (metres).
    pub position: [f32; 3],
    /// Rotation about x, then y, then z (degrees), applied about the shape's origin.
    pub rotation_deg: [f32; 3],
}

impl Placement {
    /// Applies the placement to a point of the shape frame.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        let [rx, ry, rz] = self.rotation_deg.map(f32::to_radians);
        Quat::from_euler(EulerRot::ZYX, rz, ry, rx) * p + Vec3::from(self.position)
    }
}

fn positive(field: &'static str, value: f32) -> Result<f32, ShapeError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ShapeError::BadDimension { field, value })
    }
}

fn check_count(count: usize) -> Result<(), ShapeError> {
    if count > MAX_PARTICLES {
        Err(ShapeError::TooManyParticles {
            count,
            limit: MAX_PARTICLES,
        })
    } else {
        Ok(())
    }
}

/// An axis-aligned ellipsoid of the toy.
struct Ellipsoid {
    centre: Vec3,
    radii: Vec3,
}

impl Ellipsoid {
    fn contains(&self, p: Vec3) -> bool {
        ((p - self.centre) / self.radii).length_squared() <= 1.0
    }
}

fn toy_parts(size: f32) -> Vec<Ellipsoid> {
    let s = size;
    let e = |c: [f32; 3], r: [f32; 3]| Ellipsoid {
        centre: Vec3::from(c) * s,
        radii: Vec3::from(r) * s,
    };
    vec![
        e([0.0, 0.0, 0.30], [0.50, 0.30, 0.22]),   // body
        e([0.55, 0.0, 0.52], [0.22, 0.22, 0.22]),  // head
        e([0.30, 0.20, 0.12], [0.10, 0.10, 0.12]), // front left leg
        e([0.30, -0.20, 0.12], [0.10, 0.10, 0.12]),
        e([-0.30, 0.20, 0.12], [0.10, 0.10, 0.12]),
        e([-0.30, -0.20, 0.12], [0.10, 0.10, 0.12]),
    ]
}

/// Keeps, in each voxel of size `spacing`, the point nearest the voxel centre.
fn voxel_thin(points: Vec<Vec3>, spacing: f32) -> Vec<Vec3> {
    let mut best: BTreeMap<[i32; 3], (f32, Vec3)> = BTreeMap::new();
    for p in points {
        let cell = (p / spacing).floor();
        let key = [cell.x as i32, cell.y as i32, cell.z as i32];
        let d = p.distance_squared((cell + Vec3::splat(0.5)) * spacing);
        best.entry(key)
            .and_modify(|e| {
                if d < e.0 {
                    *e = (d, p)
                }
            })
            .or_insert((d, p));
    }
    best.into_values().map(|(_, p)| p).collect()
}

/// Points on the surface of an ellipsoid (Fibonacci lattice), about `spacing` apart.
fn ellipsoid_surface(e: &Ellipsoid, spacing: f32) -> Vec<Vec3> {
    let r = e.radii;
    let area = 4.0 * std::f32::consts::PI * ((r.x * r.y + r.y * r.z + r.z * r.x) / 3.0);
    let count = ((area / (spacing * spacing)).ceil() as usize).max(8);
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..count)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f32 + 0.5) / count as f32;
            let ring = (1.0 - z * z).sqrt();
            let phi = golden * k as f32;
            e.centre + Vec3::new(ring * phi.cos(), ring * phi.sin(), z) * r
        })
        .collect()
}

impl ShapeSpec {
    /// The particle positions of the shape, placed, in a deterministic order.
    pub fn sample(&self, placement: &Placement) -> Result<Vec<Vec3>, ShapeError> {
        let points = match *self {
            ShapeSpec::Rope {
                length,
                radius,
                spacing,
            } => {
                let (length, radius, h) = (
                    positive("length", length)?,
                    positive("radius", radius)?,
                    positive("spacing", spacing)?,
                );
                let along = (length / h).round() as usize + 1;
                let across = (radius / h).floor() as i32;
                check_count(along * ((2 * across + 1) as usize).pow(2))?;
                let mut points = Vec::new();
                for i in 0..along {
                    for j in -across..=across {
                        for k in -across..=across {
                            let (y, z) = (j as f32 * h, k as f32 * h);
                            if y * y + z * z <= radius * radius * 1.0001 {
                                points.push(Vec3::new(i as f32 * h - length / 2.0, y, z));
                            }
                        }
                    }
                }
                points
            }
            ShapeSpec::Cloth {
                width,
                depth,
                spacing,
            } => {
                let (width, depth, h) = (
                    positive("width", width)?,
                    positive("depth", depth)?,
                    positive("spacing", spacing)?,
                );
                let (nx, ny) = (
                    (width / h).round() as usize + 1,
                    (depth / h).round() as usize + 1,
                );
                check_count(nx * ny)?;
                let (dx, dy) = (
                    width / (nx - 1).max(1) as f32,
                    depth / (ny - 1).max(1) as f32,
                );
                (0..ny)
                    .flat_map(|j| {
                        (0..nx).map(move |i| {
                            Vec3::new(
                                i as f32 * dx - width / 2.0,
                                j as f32 * dy - depth / 2.0,
                                0.0,
                            )
                        })
                    })
                    .collect()
            }
            ShapeSpec::Toy { size, spacing } => {
                let (size, h) = (positive("size", size)?, positive("spacing", spacing)?);
                let parts = toy_parts(size);
                let lo = Vec3::new(-0.6, -0.35, 0.0) * size;
                let hi = Vec3::new(0.8, 0.35, 0.75) * size;
                let cells = ((hi - lo) / h).ceil();
                check_count((cells.x * cells.y * cells.z) as usize)?;
                let mut points = Vec::new();
                for i in 0..cells.x as i32 {
                    for j in 0..cells.y as i32 {
                        for k in 0..cells.z as i32 {
                            let p = lo + (Vec3::new(i as f32, j as f32, k as f32) + 0.5) * h;
                            if parts.iter().any(|e| e.contains(p)) {
                                points.push(p);
                            }
                        }
                    }
                }
                for (n, part) in parts.iter().enumerate() {
                    let hidden = |p: &Vec3| {
                        parts
                            .iter()
                            .enumerate()
                            .any(|(m, o)| m != n && o.contains(*p))
                    };
                    points.extend(
                        ellipsoid_surface(part, h)
                            .into_iter()
                            .filter(|p| !hidden(p)),
                    );
                }
                voxel_thin(points, h)
            }
        };
        let floor = points.iter().map(|p| p.z).fold(f32::MAX, f32::min);
        Ok(points
            .into_iter()
            .map(|p| placement.apply(p - Vec3::Z * floor))
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shapes_rest_on_their_placement_and_bad_sizes_are_named() {
        let placement = Placement {
            position: [0.3, 0.0, 0.0],
            ..Placement::default()
        };
        for spec in [
            ShapeSpec::Rope {
                length: 0.3,
                radius: 0.01,
                spacing: 0.005,
            },
            ShapeSpec::Cloth {
                width: 0.2,
                depth: 0.1,
                spacing: 0.01,
            },
            ShapeSpec::Toy {
                size: 0.15,
                spacing: 0.01,
            },
        ] {
            let points = spec.sample(&placement).unwrap();
            assert!(points.len() > 50, "{spec:?}: {}", points.len());
            let min_z = points.iter().map(|p| p.z).fold(f32::MAX, f32::min);
            assert!(min_z.abs() < 1e-5, "{spec:?} lowest point at {min_z}");
        }
        let bad = ShapeSpec::Rope {
            length: 0.3,
            radius: -1.0,
            spacing: 0.005,
        };
        assert_eq!(
            bad.sample(&placement),
            Err(ShapeError::BadDimension {
                field: "radius",
                value: -1.0
            })
        );
    }
}
