//! Object descriptions: a procedural shape (or particle arrays), where it is
//! placed, how its springs are built and its material. Read from TOML.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

use super::body::{Body, BodyError};
use super::material::{Material, SpringParams};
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
    /// The shape.
    pub shape: ShapeSpec,
    /// Where it is placed.
    #[serde(default)]
    pub placement: Placement,
    /// How its springs are built.
    #[serde(default)]
    pub springs: SpringParams,
    /// Its material.
    #[serde(default)]
    pub material: Material,
}

impl ObjectSpec {
    /// Reads an object description from a TOML file; unknown keys are errors.
    pub fn from_file(path: &Path) -> Result<Self, ObjectError> {
        let text = std::fs::read_to_string(path).map_err(|source| ObjectError::Read {
            path: path.into(),
            source,
        })?;
        toml::from_str(&text).map_err(|source| ObjectError::Parse {
            path: path.into(),
            source,
        })
    }

    /// Samples the shape and builds the body.
    pub fn build(&self) -> Result<Body, ObjectError> {
        let positions =
            self.shape
                .sample(&self.placement)
                .map_err(|source| ObjectError::Shape {
                    name: self.name.clone(),
                    source,
                })?;
        Body::from_rest_positions(&positions, &self.springs, self.material.clone()).map_err(
            |source| ObjectError::Body {
                name: self.name.clone(),
                source,
            },
        )
    }
}
