//! Object descriptions: a procedural shape or particle files, where it is
//! placed, how its springs are built and its material. Read from TOML.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::body::{Body, BodyArrays, BodyError};
use super::material::{Material, SpringParams};
use super::particle_file::{ParticleFileError, read_particles, read_springs, read_stiffness};
use super::shape::{Placement, ShapeError, ShapeSpec};

/// Why an object could not be read or built.
#[derive(Debug, Error)]
pub enum ObjectError {
    /// The file could not be read.
    #[error("cannot read object file {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a valid object description.
    #[error("object file {path}: {source}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the TOML reader said, with the field and line.
        source: toml::de::Error,
    },
    /// The shape could not be sampled.
    #[error("object `{name}`: [shape]: {source}")]
    Shape {
        /// The object.
        name: String,
        /// Why.
        source: ShapeError,
    },
    /// Neither or both of `[shape]` and `[files]` are given.
    #[error(
        "object `{name}` needs exactly one of [shape] (a procedural shape) and [files] (particle files)"
    )]
    Source {
        /// The object.
        name: String,
    },
    /// A particle, spring or stiffness file could not be read.
    #[error("object `{name}`: [files]: {source}")]
    File {
        /// The object.
        name: String,
        /// Why.
        source: ParticleFileError,
    },
    /// The body could not be built.
    #[error("object `{name}`: {source}")]
    Body {
        /// The object.
        name: String,
        /// Why.
        source: BodyError,
    },
}

/// A deformable object as described in a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// Name, for messages.
    pub name: String,
    /// A procedural shape ...
    #[serde(default)]
    pub shape: Option<ShapeSpec>,
    /// ... or particle files, relative to the object file.
    #[serde(default)]
    pub files: Option<ParticleFiles>,
    /// Where it is placed.
    #[serde(default)]
    pub placement: Placement,
    /// How its springs are built.
    #[serde(default)]
    pub springs: SpringParams,
    /// Its material.
    #[serde(default)]
    pub material: Material,
    /// The folder relative file names are taken from.
    #[serde(skip)]
    pub base_dir: PathBuf,
}

/// A calibrated object a user brings: particles, and optionally its springs
/// and their stiffness (otherwise built from `[springs]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticleFiles {
    /// Particle positions: `.npy` (N x 3 float32) or `.ply`.
    pub particles: PathBuf,
    /// Springs: `.npy`, M x 2 particle indices.
    #[serde(default)]
    pub springs: Option<PathBuf>,
    /// Per-spring stiffness Y: `.npy`, M float32.
    #[serde(default)]
    pub stiffness: Option<PathBuf>,
}

impl ObjectSpec {
    /// Reads an object description from a TOML file; unknown keys are errors.
    pub fn from_file(path: &Path) -> Result<Self, ObjectError> {
        let text = std::fs::read_to_string(path).map_err(|source| ObjectError::Read {
            path: path.into(),
            source,
        })?;
        let mut spec: Self = toml::from_str(&text).map_err(|source| ObjectError::Parse {
            path: path.into(),
            source,
        })?;
        spec.base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(spec)
    }

    /// Samples the shape (or reads the files) and builds the body.
    pub fn build(&self) -> Result<Body, ObjectError> {
        let name = || self.name.clone();
        let arrays = match (&self.shape, &self.files) {
            (Some(shape), None) => BodyArrays {
                positions: shape
                    .sample(&self.placement)
                    .map_err(|source| ObjectError::Shape {
                        name: name(),
                        source,
                    })?,
                ..BodyArrays::default()
            },
            (None, Some(files)) => {
                let file = |source| ObjectError::File {
                    name: name(),
                    source,
                };
                let at = |p: &PathBuf| self.base_dir.join(p);
                let positions = read_particles(&at(&files.particles)).map_err(file)?;
                BodyArrays {
                    positions: positions
                        .into_iter()
                        .map(|p| self.placement.apply(p))
                        .collect(),
                    masses: None,
                    springs: files
                        .springs
                        .as_ref()
                        .map(|p| read_springs(&at(p)))
                        .transpose()
                        .map_err(file)?,
                    stiffness: files
                        .stiffness
                        .as_ref()
                        .map(|p| read_stiffness(&at(p)))
                        .transpose()
                        .map_err(file)?,
                }
            }
            _ => return Err(ObjectError::Source { name: name() }),
        };
        Body::from_arrays(arrays, &self.springs, self.material.clone()).map_err(|source| {
            ObjectError::Body {
                name: name(),
                source,
            }
        })
    }
}
