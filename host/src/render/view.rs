//! A camera placed in the world: pinhole intrinsics (OpenCV convention, z
//! forward, y down), scaled to the image size asked for, and the
//! world-to-camera transform.

use glam::{Affine3A, Mat3, Vec3};

use crate::task::spec::Camera;

/// One camera ready to project points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Image width (pixels).
    pub width: usize,
    /// Image height (pixels).
    pub height: usize,
    /// Focal lengths and principal point (pixels).
    pub fx: f32,
    /// See `fx`.
    pub fy: f32,
    /// See `fx`.
    pub cx: f32,
    /// See `fx`.
    pub cy: f32,
    /// World to camera.
    pub world_to_camera: Affine3A,
}

impl View {
    /// `camera` fixed to `mount` (its mount frame in the world), rendered at
    /// `size` (width, height; the camera's own when `None`), intrinsics scaled to it.
    pub fn new(camera: &Camera, mount: Affine3A, size: Option<(usize, usize)>) -> Self {
        let (width, height) = size.unwrap_or((camera.width as usize, camera.height as usize));
        let sx = width as f32 / camera.width as f32;
        let sy = height as f32 / camera.height as f32;
        let rows = camera.rotation;
        let rotation = Mat3::from_cols(
            Vec3::new(rows[0][0], rows[1][0], rows[2][0]),
            Vec3::new(rows[0][1], rows[1][1], rows[2][1]),
            Vec3::new(rows[0][2], rows[1][2], rows[2][2]),
        );
        let camera_to_mount = Affine3A::from_mat3_translation(rotation, camera.position.into());
        Self {
            width,
            height,
            fx: camera.fx * sx,
            fy: camera.fy * sy,
            // Pixel centres scale about the image corner.
            cx: (camera.cx + 0.5) * sx - 0.5,
            cy: (camera.cy + 0.5) * sy - 0.5,
            world_to_camera: (mount * camera_to_mount).inverse(),
        }
    }

    /// A camera-frame point in pixels (u right, v down) and its depth.
    pub fn project(&self, p: Vec3) -> (f32, f32, f32) {
        (
            self.fx * p.x / p.z + self.cx,
            self.fy * p.y / p.z + self.cy,
            p.z,
        )
    }

    /// The camera's position in the world.
    pub fn eye(&self) -> Vec3 {
        self.world_to_camera.inverse().translation.into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::spec::Mount;

    #[test]
    fn a_point_on_the_optical_axis_projects_to_the_principal_point() {
        let camera = Camera {
            width: 848,
            height: 480,
            fx: 400.0,
            fy: 400.0,
            cx: 424.0,
            cy: 240.0,
            rotation: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            position: [0.0, 0.0, -1.0],
            mount: Mount::Base,
        };
        let view = View::new(&camera, Affine3A::IDENTITY, None);
        let (u, v, z) = view.project(view.world_to_camera.transform_point3(Vec3::ZERO));
        assert!((u - 424.0).abs() < 1e-4 && (v - 240.0).abs() < 1e-4 && (z - 1.0).abs() < 1e-6);
        let half = View::new(&camera, Affine3A::IDENTITY, Some((424, 240)));
        let (u, v, _) = half.project(Vec3::new(0.0, 0.0, 1.0));
        assert!(
            (u - 211.75).abs() < 1e-4 && (v - 119.75).abs() < 1e-4,
            "{u} {v}"
        );
        assert!((view.eye() - Vec3::new(0.0, 0.0, -1.0)).length() < 1e-6);
    }
}
