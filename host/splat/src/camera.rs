//! A pinhole camera in OpenCV's convention: x right, y down, z forward;
//! a point (x, y, z) in the camera's frame projects to
//! u = fx x / z + cx, v = fy y / z + cy, and pixel (i, j) is sampled at
//! its centre u = i, v = j (the reference rasteriser's convention when
//! cx = (W - 1) / 2). Read from JSON: `fx`, `fy`, `cx`, `cy` in pixels
//! and `world_to_camera`, a 4 x 4 row-major matrix.

use glam::{Affine3A, Mat3, Mat4, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// A camera as its JSON file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point, pixels.
    pub cx: f32,
    /// Principal point, pixels.
    pub cy: f32,
    /// World to camera, row-major 4 x 4.
    pub world_to_camera: [[f32; 4]; 4],
}

/// Why a camera was refused.
#[derive(Debug, Error)]
pub enum CameraError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not the camera JSON.
    #[error("{}: not a camera ({source}); give fx, fy, cx, cy in pixels and world_to_camera as a 4 x 4 row-major matrix", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's reason.
        source: serde_json::Error,
    },
    /// A focal length is not a positive number, or a value is not finite.
    #[error("the camera's {0} must be a finite number{1}")]
    Value(&'static str, &'static str),
    /// The matrix is not a rigid transform.
    #[error("world_to_camera is not a rigid transform: {0}")]
    NotRigid(&'static str),
    /// The image has no pixels.
    #[error("the image size {0}x{1} has no pixels")]
    Size(usize, usize),
}

/// A camera placed in the world with its image size.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Focal length along x, pixels.
    pub fx: f32,
    /// Focal length along y, pixels.
    pub fy: f32,
    /// Principal point, pixels.
    pub cx: f32,
    /// Principal point, pixels.
    pub cy: f32,
    /// World to camera.
    pub world_to_camera: Affine3A,
    /// Pixels across.
    pub width: usize,
    /// Pixels down.
    pub height: usize,
}

impl Camera {
    /// The camera of `file` at `width` x `height`, checked: positive focal
    /// lengths, finite values, a rigid world_to_camera.
    pub fn new(file: &CameraFile, width: usize, height: usize) -> Result<Self, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError::Size(width, height));
        }
        for (name, value) in [("fx", file.fx), ("fy", file.fy)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(CameraError::Value(name, " above 0"));
            }
        }
        for (name, value) in [("cx", file.cx), ("cy", file.cy)] {
            if !value.is_finite() {
                return Err(CameraError::Value(name, ""));
            }
        }
        let rows = file.world_to_camera;
        if rows.iter().flatten().any(|v| !v.is_finite()) {
            return Err(CameraError::Value("world_to_camera", ""));
        }
        if rows[3] != [0.0, 0.0, 0.0, 1.0] {
            return Err(CameraError::NotRigid("its last row must be 0 0 0 1"));
        }
        let m = Mat4::from_cols_array_2d(&rows).transpose();
        let rotation = Mat3::from_mat4(m);
        let gram = rotation.transpose() * rotation;
        let off = (gram - Mat3::IDENTITY).to_cols_array();
        if off.iter().any(|v| v.abs() > 1e-4) {
            return Err(CameraError::NotRigid(
                "its upper 3 x 3 block must be a rotation (orthonormal)",
            ));
        }
        if rotation.determinant() < 0.0 {
            return Err(CameraError::NotRigid(
                "its upper 3 x 3 block is a reflection",
            ));
        }
        Ok(Self {
            fx: file.fx,
            fy: file.fy,
            cx: file.cx,
            cy: file.cy,
            world_to_camera: Affine3A::from_mat4(m),
            width,
            height,
        })
    }

    /// The camera in the JSON file at `path`, at `width` x `height`.
    pub fn read(path: &Path, width: usize, height: usize) -> Result<Self, CameraError> {
        let text = std::fs::read_to_string(path).map_err(|source| CameraError::Read {
            path: path.into(),
            source,
        })?;
        let file: CameraFile = serde_json::from_str(&text).map_err(|source| CameraError::Json {
            path: path.into(),
            source,
        })?;
        Self::new(&file, width, height)
    }

    /// The camera's file form.
    pub fn file(&self) -> CameraFile {
        CameraFile {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
            world_to_camera: Mat4::from(self.world_to_camera)
                .transpose()
                .to_cols_array_2d(),
        }
    }

    /// The camera centre in world coordinates.
    pub fn centre(&self) -> Vec3 {
        self.world_to_camera.inverse().translation.into()
    }

    /// The camera looking from `eye` at `target` with `up` roughly up in
    /// the image, its focal length `f` and principal point at the image's
    /// centre ((W - 1) / 2, (H - 1) / 2).
    pub fn looking_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3,
        f: f32,
        width: usize,
        height: usize,
    ) -> Self {
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
        let down = forward.cross(right);
        let camera_to_world = Mat4::from_cols(
            right.extend(0.0),
            down.extend(0.0),
            forward.extend(0.0),
            eye.extend(1.0),
        );
        Self {
            fx: f,
            fy: f,
            cx: (width as f32 - 1.0) / 2.0,
            cy: (height as f32 - 1.0) / 2.0,
            world_to_camera: Affine3A::from_mat4(camera_to_world.inverse()),
            width,
            height,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_camera_round_trips_through_its_file_and_projects_as_opencv_does() {
        let camera = Camera::looking_at(
            Vec3::new(0.0, -1.0, 0.5),
            Vec3::ZERO,
            Vec3::Z,
            500.0,
            64,
            48,
        );
        let again = Camera::new(&camera.file(), 64, 48).unwrap();
        assert!((again.centre() - Vec3::new(0.0, -1.0, 0.5)).length() < 1e-5);
        // The target lies on the optical axis: at the principal point.
        let p = again.world_to_camera.transform_point3(Vec3::ZERO);
        assert!(p.z > 0.0 && p.x.abs() < 1e-5 && p.y.abs() < 1e-5);
        // Up in the world is up in the image (v decreases).
        let up = again
            .world_to_camera
            .transform_point3(Vec3::new(0.0, 0.0, 0.1));
        assert!(up.y < 0.0);
    }

    #[test]
    fn bad_cameras_are_refused_naming_what_is_wrong() {
        let mut file = Camera::looking_at(Vec3::ONE, Vec3::ZERO, Vec3::Z, 300.0, 8, 8).file();
        file.fx = 0.0;
        assert!(
            Camera::new(&file, 8, 8)
                .unwrap_err()
                .to_string()
                .contains("fx")
        );
        file.fx = 300.0;
        file.world_to_camera[0][0] *= 2.0;
        assert!(
            Camera::new(&file, 8, 8)
                .unwrap_err()
                .to_string()
                .contains("rotation")
        );
        file.world_to_camera[3] = [0.0, 0.0, 1.0, 1.0];
        assert!(
            Camera::new(&file, 8, 8)
                .unwrap_err()
                .to_string()
                .contains("last row")
        );
        assert!(matches!(
            Camera::new(&file, 0, 8),
            Err(CameraError::Size(0, 8))
        ));
    }
}
