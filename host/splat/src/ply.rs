//! The PLY file a 3D Gaussian splatting run writes, read and written: one
//! `vertex` element of floats `x y z`, `nx ny nz` (unused), `f_dc_0..2`,
//! `f_rest_*` (0, 9, 24 or 45 of them for SH degree 0 to 3, channel-major:
//! red's coefficients 1.., then green's, then blue's), `opacity` as a logit,
//! `scale_0..2` as logarithms and `rot_0..3`, a quaternion with w first.
//!
//! Read: the opacity through a sigmoid, the scales through exp, the
//! quaternion normalised (a file's quaternions need not be unit; the count
//! of those that were not is reported). A file without one of the
//! properties, a value that is not finite, a scale that is zero once
//! exponentiated, or a zero quaternion is refused, naming the Gaussian and
//! the property.

use glam::{Quat, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, ElementDef, Encoding, Ply, Property, PropertyAccess, PropertyAccessResult,
    PropertyDef, PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;
use std::io::{BufReader, Write};
use std::path::{Path, PathBuf};
use thiserror::Error;

use crate::gaussians::{Gaussians, MAX_SH_DEGREE, coefficients};

/// `f_rest_*` properties of the highest degree.
const MAX_REST: usize = 3 * (coefficients(MAX_SH_DEGREE) - 1);
/// Floats of one record: position, f_dc, opacity, scales, rotation, f_rest.
const SLOTS: usize = 14 + MAX_REST;
const X: usize = 0;
const DC: usize = 3;
const OPACITY: usize = 6;
const SCALE: usize = 7;
const ROT: usize = 10;
const REST: usize = 14;
/// A quaternion whose length is off 1 by more than this counts as not unit.
const UNIT_TOLERANCE: f32 = 1e-3;

/// Why a splat file was refused.
#[derive(Debug, Error)]
pub enum PlyError {
    /// The file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a PLY file the parser reads.
    #[error("{}: not a PLY file ({source})", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// The parser's reason.
        source: ply_rs_bw::parser::ParseError,
    },
    /// The file has no `vertex` element.
    #[error("{}: no `vertex` element; a 3DGS PLY holds its Gaussians as vertices", path.display())]
    NoVertices {
        /// The file.
        path: PathBuf,
    },
    /// A property of the 3DGS layout is missing or not a float.
    #[error("{}: the vertices have no float property `{property}`, which a 3DGS PLY has (x y z, f_dc_0..2, opacity, scale_0..2, rot_0..3)", path.display())]
    Missing {
        /// The file.
        path: PathBuf,
        /// The property.
        property: String,
    },
    /// The number of `f_rest_*` properties is not that of an SH degree.
    #[error("{}: {found} f_rest_* properties; a 3DGS PLY of SH degree 0, 1, 2 or 3 has 0, 9, 24 or 45", path.display())]
    Degree {
        /// The file.
        path: PathBuf,
        /// How many it has.
        found: usize,
    },
    /// A value that cannot be rendered.
    #[error("{}: Gaussian {index}: {property} {problem}", path.display())]
    Value {
        /// The file.
        path: PathBuf,
        /// The Gaussian (vertex) index.
        index: usize,
        /// The property.
        property: String,
        /// What is wrong.
        problem: &'static str,
    },
}

/// What reading a file repaired.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Repairs {
    /// Quaternions whose length was not 1, normalised.
    pub normalised: usize,
}

/// One vertex's floats, by slot.
struct Record {
    values: [f32; SLOTS],
}

/// The slot of property `name`, if the renderer reads it.
fn slot(name: &str) -> Option<usize> {
    let numbered = |prefix: &str, count: usize, base: usize| {
        let i: usize = name.strip_prefix(prefix)?.parse().ok()?;
        (i < count).then_some(base + i)
    };
    match name {
        "x" => Some(X),
        "y" => Some(X + 1),
        "z" => Some(X + 2),
        "opacity" => Some(OPACITY),
        _ => numbered("f_dc_", 3, DC)
            .or_else(|| numbered("scale_", 3, SCALE))
            .or_else(|| numbered("rot_", 4, ROT))
            .or_else(|| numbered("f_rest_", MAX_REST, REST)),
    }
}

impl PropertyAccess for Record {
    fn new() -> Self {
        Self {
            values: [0.0; SLOTS],
        }
    }

    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        let Some(at) = slot(name) else {
            return PropertyAccessResult::Ignored;
        };
        self.values[at] = match property {
            Property::Float(v) => v,
            Property::Double(v) => v as f32,
            _ => return PropertyAccessResult::UnsupportedType,
        };
        PropertyAccessResult::Set
    }

    fn get_float(&self, name: &str) -> Option<f32> {
        Some(slot(name).map_or(0.0, |at| self.values[at]))
    }
}

/// The names of the properties a file of SH degree `degree` holds, in the reference's order.
fn property_names(degree: usize) -> Vec<String> {
    let rest = 3 * (coefficients(degree) - 1);
    let mut names: Vec<String> = ["x", "y", "z", "nx", "ny", "nz"].map(String::from).to_vec();
    names.extend((0..3).map(|i| format!("f_dc_{i}")));
    names.extend((0..rest).map(|i| format!("f_rest_{i}")));
    names.push("opacity".into());
    names.extend((0..3).map(|i| format!("scale_{i}")));
    names.extend((0..4).map(|i| format!("rot_{i}")));
    names
}

/// Reads the Gaussians of the 3DGS PLY at `path`, and what was repaired.
pub fn read_ply(path: &Path) -> Result<(Gaussians, Repairs), PlyError> {
    let io = |source| PlyError::Io {
        path: path.into(),
        source,
    };
    let parse = |source: ply_rs_bw::parser::ParseError| PlyError::Parse {
        path: path.into(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let mut reader = Reader::new(BufReader::new(file));
    let parser = Parser::<Record>::new();
    let header = parser.read_header(&mut reader).map_err(parse)?;
    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| PlyError::NoVertices { path: path.into() })?;
    let is_float = |name: &str| {
        vertex.properties.get(name).is_some_and(|p| {
            matches!(
                p.data_type,
                PropertyType::Scalar(ScalarType::Float | ScalarType::Double)
            )
        })
    };
    let rest = (0..)
        .take_while(|i| vertex.properties.contains_key(&format!("f_rest_{i}")))
        .count();
    let degree = (0..=MAX_SH_DEGREE)
        .find(|&d| 3 * (coefficients(d) - 1) == rest)
        .ok_or_else(|| PlyError::Degree {
            path: path.into(),
            found: rest,
        })?;
    for name in property_names(degree) {
        if !name.starts_with('n') && !is_float(&name) {
            return Err(PlyError::Missing {
                path: path.into(),
                property: name,
            });
        }
    }
    // Elements before the vertices are read and dropped, in order.
    let mut records = Vec::new();
    for (name, element) in &header.elements {
        let read = parser
            .read_payload_for_element(&mut reader, element, &header)
            .map_err(parse)?;
        if name == "vertex" {
            records = read;
            break;
        }
    }
    from_records(path, &records, degree)
}

/// The Gaussians of `records`, activated and checked.
fn from_records(
    path: &Path,
    records: &[Record],
    degree: usize,
) -> Result<(Gaussians, Repairs), PlyError> {
    let names = property_names(degree);
    let mut gaussians = Gaussians::new(degree);
    let mut repairs = Repairs::default();
    let k = coefficients(degree);
    let mut sh = vec![0.0; 3 * k];
    for (index, record) in records.iter().enumerate() {
        let bad = |property: &str, problem| PlyError::Value {
            path: path.into(),
            index,
            property: property.into(),
            problem,
        };
        let v = &record.values;
        for name in names.iter().filter(|n| !n.starts_with('n')) {
            let at = slot(name).expect("a listed property has a slot");
            if !v[at].is_finite() {
                return Err(bad(name, "is not a finite number"));
            }
        }
        let scale = Vec3::new(v[SCALE], v[SCALE + 1], v[SCALE + 2]).exp();
        for (axis, s) in scale.to_array().into_iter().enumerate() {
            if s == 0.0 || !s.is_finite() {
                return Err(bad(
                    &format!("scale_{axis}"),
                    "is zero or infinite once exponentiated (scales are stored as logarithms)",
                ));
            }
        }
        // w first in the file.
        let q = Quat::from_xyzw(v[ROT + 1], v[ROT + 2], v[ROT + 3], v[ROT]);
        let length = q.length();
        if length == 0.0 {
            return Err(bad("rot_0..3", "is a zero quaternion"));
        }
        if (length - 1.0).abs() > UNIT_TOLERANCE {
            repairs.normalised += 1;
        }
        for c in 0..3 {
            sh[c] = v[DC + c];
            for j in 1..k {
                sh[3 * j + c] = v[REST + c * (k - 1) + (j - 1)];
            }
        }
        gaussians.push(
            Vec3::new(v[X], v[X + 1], v[X + 2]),
            scale,
            q / length,
            1.0 / (1.0 + (-v[OPACITY]).exp()),
            &sh,
        );
    }
    Ok((gaussians, repairs))
}

/// Writes `gaussians` as a binary 3DGS PLY at `path` (opacity as a logit,
/// scales as logarithms), through a temporary file renamed into place.
pub fn write_ply(path: &Path, gaussians: &Gaussians) -> Result<(), PlyError> {
    let io = |source| PlyError::Io {
        path: path.into(),
        source,
    };
    let degree = gaussians.degree;
    let k = coefficients(degree);
    let mut ply = Ply::<Record>::new();
    ply.header.encoding = Encoding::BinaryLittleEndian;
    let mut element = ElementDef::new("vertex".into());
    for name in property_names(degree) {
        element.properties.add(PropertyDef::new(
            name,
            PropertyType::Scalar(ScalarType::Float),
        ));
    }
    ply.header.elements.add(element);
    let records = (0..gaussians.len())
        .map(|i| {
            let mut v = [0.0f32; SLOTS];
            let p = gaussians.positions[i];
            v[X..X + 3].copy_from_slice(&p.to_array());
            let sh = gaussians.sh_of(i);
            for c in 0..3 {
                v[DC + c] = sh[c];
                for j in 1..k {
                    v[REST + c * (k - 1) + (j - 1)] = sh[3 * j + c];
                }
            }
            let o = gaussians.opacities[i].clamp(1e-7, 1.0 - 1e-7);
            v[OPACITY] = (o / (1.0 - o)).ln();
            v[SCALE..SCALE + 3].copy_from_slice(&gaussians.scales[i].to_array().map(f32::ln));
            let q = gaussians.rotations[i];
            v[ROT..ROT + 4].copy_from_slice(&[q.w, q.x, q.y, q.z]);
            Record { values: v }
        })
        .collect();
    ply.payload.insert("vertex".into(), records);
    let mut bytes = Vec::new();
    Writer::new().write_ply(&mut bytes, &mut ply).map_err(io)?;
    let partial = path.with_extension("ply.partial");
    std::fs::File::create(&partial)
        .and_then(|mut f| f.write_all(&bytes).and_then(|_| f.sync_all()))
        .and_then(|_| std::fs::rename(&partial, path))
        .map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn some(degree: usize, n: usize) -> Gaussians {
        let mut g = Gaussians::new(degree);
        for i in 0..n {
            let f = i as f32;
            let sh: Vec<f32> = (0..g.sh_stride()).map(|j| 0.01 * (j as f32 + f)).collect();
            g.push(
                Vec3::new(f, -f, 0.5 * f),
                Vec3::new(0.01, 0.02, 0.03 + 0.001 * f),
                Quat::from_rotation_y(0.1 * f),
                0.25 + 0.05 * f,
                &sh,
            );
        }
        g
    }

    #[test]
    fn every_degree_round_trips() {
        let dir = tempfile::tempdir().unwrap();
        for degree in 0..=3 {
            let g = some(degree, 5);
            let path = dir.path().join(format!("d{degree}.ply"));
            write_ply(&path, &g).unwrap();
            let (back, repairs) = read_ply(&path).unwrap();
            assert_eq!(repairs, Repairs::default());
            assert_eq!(back.degree, degree);
            assert_eq!(back.sh, g.sh, "SH of degree {degree}");
            for i in 0..5 {
                assert!((back.positions[i] - g.positions[i]).length() < 1e-6);
                assert!((back.scales[i] - g.scales[i]).length() < 1e-7);
                assert!(back.rotations[i].angle_between(g.rotations[i]) < 1e-3);
                assert!((back.opacities[i] - g.opacities[i]).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn bad_files_are_refused_or_repaired_saying_which() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.ply");
        let write = |g: &Gaussians| write_ply(&path, g).unwrap();
        let mut g = some(1, 3);
        g.positions[1].y = f32::NAN;
        write(&g);
        let message = read_ply(&path).unwrap_err().to_string();
        assert!(
            message.contains("Gaussian 1: y is not a finite number"),
            "{message}"
        );

        let mut g = some(0, 3);
        g.scales[2].x = 0.0;
        write(&g);
        let message = read_ply(&path).unwrap_err().to_string();
        assert!(message.contains("Gaussian 2: scale_0"), "{message}");

        let mut g = some(0, 3);
        g.rotations[0] = Quat::from_xyzw(0.0, 0.0, 0.0, 2.0);
        write(&g);
        let (back, repairs) = read_ply(&path).unwrap();
        assert_eq!(repairs.normalised, 1);
        assert!((back.rotations[0].length() - 1.0).abs() < 1e-6);

        std::fs::write(&path, b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n").unwrap();
        let message = read_ply(&path).unwrap_err().to_string();
        assert!(message.contains("no float property `f_dc_0`"), "{message}");
        std::fs::write(&path, b"not a ply").unwrap();
        assert!(matches!(read_ply(&path), Err(PlyError::Parse { .. })));
    }
}
