//! Reading a user's object from files: particles as `.npy` (N x 3 float32)
//! or `.ply` (vertex x, y, z), and optionally springs (`.npy`, M x 2
//! integers) and per-spring stiffness (`.npy`, M floats).

use glam::Vec3;
use ply_rs_bw::parser::Parser;
use ply_rs_bw::ply::{DefaultElement, Property};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Why an object file could not be read.
#[derive(Debug, Error)]
pub enum ParticleFileError {
    /// The file could not be opened or read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a readable `.npy` or `.ply`.
    #[error("{path} is not a valid {format} file: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// The format expected.
        format: &'static str,
        /// What was wrong.
        reason: String,
    },
    /// The array has the wrong shape or element type.
    #[error("{path} holds a {found} array, but {expected} was expected")]
    Shape {
        /// The file.
        path: PathBuf,
        /// What it holds.
        found: String,
        /// What it must hold.
        expected: &'static str,
    },
    /// The extension is neither `.npy` nor `.ply`.
    #[error("{path}: particles must be a .npy (N x 3 float32) or .ply file")]
    Extension {
        /// The file.
        path: PathBuf,
    },
}

fn read_bytes(path: &Path) -> Result<Vec<u8>, ParticleFileError> {
    std::fs::read(path).map_err(|source| ParticleFileError::Read {
        path: path.into(),
        source,
    })
}

/// An `.npy` array's shape and its elements as `T`.
fn read_npy<T: npyz::Deserialize>(
    path: &Path,
    expected: &'static str,
) -> Result<(Vec<u64>, Vec<T>), ParticleFileError> {
    let bytes = read_bytes(path)?;
    let format = |reason: String| ParticleFileError::Format {
        path: path.into(),
        format: "npy",
        reason,
    };
    let npy = crate::io::npy::open(&bytes).map_err(format)?;
    let shape = npy.shape().to_vec();
    let dtype = npy.dtype().descr();
    let data = npy.into_vec::<T>().map_err(|_| ParticleFileError::Shape {
        path: path.into(),
        found: format!("{dtype} {shape:?}"),
        expected,
    })?;
    Ok((shape, data))
}

/// A trajectory from a `.npy` file: T x 8 float32, one 8-D pose per frame.
pub fn read_trajectory(path: &Path) -> Result<Vec<[f32; 8]>, ParticleFileError> {
    const EXPECTED: &str = "a T x 8 float32 array (x, y, z, qw, qx, qy, qz, gripper per frame)";
    let (shape, data) = read_npy::<f32>(path, EXPECTED)?;
    if shape.len() != 2 || shape[1] != 8 || shape[0] == 0 {
        return Err(ParticleFileError::Shape {
            path: path.into(),
            found: format!("{shape:?}"),
            expected: EXPECTED,
        });
    }
    Ok(data
        .chunks_exact(8)
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect())
}

/// The particles of `path` as plain arrays (the form plugins take).
pub fn read_particle_arrays(path: &Path) -> Result<Vec<[f32; 3]>, ParticleFileError> {
    Ok(read_particles(path)?.iter().map(|p| p.to_array()).collect())
}

/// Particle positions from a `.npy` (N x 3 float32) or `.ply` file.
pub fn read_particles(path: &Path) -> Result<Vec<Vec3>, ParticleFileError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("npy") => {
            const EXPECTED: &str = "an N x 3 float32 array";
            let (shape, data) = read_npy::<f32>(path, EXPECTED)?;
            if shape.len() != 2 || shape[1] != 3 {
                return Err(ParticleFileError::Shape {
                    path: path.into(),
                    found: format!("{shape:?}"),
                    expected: EXPECTED,
                });
            }
            Ok(data
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect())
        }
        Some("ply") => read_ply(path),
        _ => Err(ParticleFileError::Extension { path: path.into() }),
    }
}

fn read_ply(path: &Path) -> Result<Vec<Vec3>, ParticleFileError> {
    let bytes = read_bytes(path)?;
    let format = |reason: String| ParticleFileError::Format {
        path: path.into(),
        format: "ply",
        reason,
    };
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut &bytes[..])
        .map_err(|e| format(e.to_string()))?;
    let vertices = ply
        .payload
        .get("vertex")
        .ok_or_else(|| format("no `vertex` element".into()))?;
    let coordinate = |v: &DefaultElement, name: &str| match v.get(name) {
        Some(Property::Float(x)) => Ok(*x),
        Some(Property::Double(x)) => Ok(*x as f32),
        _ => Err(format(format!("a vertex has no float property `{name}`"))),
    };
    vertices
        .iter()
        .map(|v| {
            Ok(Vec3::new(
                coordinate(v, "x")?,
                coordinate(v, "y")?,
                coordinate(v, "z")?,
            ))
        })
        .collect()
}

/// Springs from a `.npy` file of M x 2 integers (int32, int64 or uint32).
pub fn read_springs(path: &Path) -> Result<Vec<[u32; 2]>, ParticleFileError> {
    const EXPECTED: &str = "an M x 2 array of int32, int64 or uint32 particle indices";
    let (shape, data): (Vec<u64>, Vec<i64>) = match read_npy::<i64>(path, EXPECTED) {
        Ok(read) => read,
        Err(ParticleFileError::Shape { .. }) => match read_npy::<i32>(path, EXPECTED) {
            Ok((shape, data)) => (shape, data.into_iter().map(i64::from).collect()),
            Err(ParticleFileError::Shape { .. }) => {
                let (shape, data) = read_npy::<u32>(path, EXPECTED)?;
                (shape, data.into_iter().map(i64::from).collect())
            }
            Err(e) => return Err(e),
        },
        Err(e) => return Err(e),
    };
    if shape.len() != 2 || shape[1] != 2 {
        return Err(ParticleFileError::Shape {
            path: path.into(),
            found: format!("{shape:?}"),
            expected: EXPECTED,
        });
    }
    if let Some(bad) = data.iter().find(|&&i| i < 0 || i > u32::MAX as i64) {
        return Err(ParticleFileError::Shape {
            path: path.into(),
            found: format!("index {bad}"),
            expected: EXPECTED,
        });
    }
    Ok(data
        .chunks_exact(2)
        .map(|c| [c[0] as u32, c[1] as u32])
        .collect())
}

/// Per-spring stiffness Y from a `.npy` file of M float32 values.
pub fn read_stiffness(path: &Path) -> Result<Vec<f32>, ParticleFileError> {
    const EXPECTED: &str = "a vector of M float32 stiffness values";
    let (shape, data) = read_npy::<f32>(path, EXPECTED)?;
    if shape.len() != 1 {
        return Err(ParticleFileError::Shape {
            path: path.into(),
            found: format!("{shape:?}"),
            expected: EXPECTED,
        });
    }
    Ok(data)
}
