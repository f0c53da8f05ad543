//! Each Gaussian onto the image, as the reference rasteriser does it: culled
//! nearer than a near plane (the reference's is at depth 0.2), its 3-D covariance R S S^T R^T carried to the image by the
//! Jacobian of the perspective map at its centre (the centre's x/z and y/z
//! first clamped to 1.3 times the half field of view), 0.3 pixels^2 added
//! to the diagonal (the low-pass), the inverse ("conic") kept, a radius of
//! three standard deviations along the major axis, the tiles it touches,
//! and its colour from its SH seen from the camera centre.

use glam::{Mat3, Vec2, Vec3};

use crate::camera::Camera;
use crate::gaussians::Gaussians;
use crate::sh;

/// The reference rasteriser's near plane: nearer than this (metres, along
/// the view axis) is culled.
pub const NEAR: f32 = 0.2;
/// Added to the 2-D covariance's diagonal, pixels^2.
pub const LOW_PASS: f32 = 0.3;
/// The image is split into square tiles of this many pixels.
pub const TILE: usize = 16;
/// How far past the image, in half-image widths, the Jacobian is taken.
const FRUSTUM_CLAMP: f32 = 1.3;

/// A Gaussian on the image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    /// Its centre, pixels.
    pub centre: Vec2,
    /// The inverse 2-D covariance (a, b, c): the exponent is
    /// -0.5 (a dx^2 + c dy^2) - b dx dy.
    pub conic: [f32; 3],
    /// Opacity, 0..1.
    pub opacity: f32,
    /// Its centre's depth along the view axis, metres.
    pub depth: f32,
    /// Its colour, RGB, 0 or more.
    pub colour: [f32; 3],
    /// The tiles it touches: columns `tiles.0..tiles.1`, rows `tiles.2..tiles.3`.
    pub tiles: [u32; 4],
    /// How far above and below its centre, in pixels, its alpha can reach
    /// 1/255 (a row further away adds nothing, so is not visited).
    pub reach: f32,
}

/// The tiles across and down of an image of `width` x `height`.
pub fn tile_grid(width: usize, height: usize) -> (usize, usize) {
    (width.div_ceil(TILE), height.div_ceil(TILE))
}

/// What projecting every Gaussian for one camera shares, found once.
#[derive(Clone, Copy, Debug)]
pub struct Projector {
    camera: Camera,
    /// Nearer than this is culled (metres).
    near: f32,
    /// The view's rotation, transposed: the rows of J W are W^T times J's rows.
    rotation_t: Mat3,
    /// The camera centre in the world, for the SH direction.
    eye: Vec3,
    /// x/z and y/z clamped to these (low, high) for the Jacobian: the
    /// frustum widened to 1.3 times the half image on each side (the image
    /// spans -0.5 to W - 0.5, pixel centres at whole numbers).
    limits: [(f32, f32); 2],
    grid: (usize, usize),
}

impl Projector {
    /// The projector of `camera`, culling nearer than `near` (metres).
    pub fn new(camera: &Camera, near: f32) -> Self {
        let widened = |size: usize, centre: f32, focal: f32| {
            let margin = (FRUSTUM_CLAMP - 1.0) * 0.5 * size as f32;
            (
                (-0.5 - margin - centre) / focal,
                (size as f32 - 0.5 + margin - centre) / focal,
            )
        };
        Self {
            camera: *camera,
            near,
            rotation_t: Mat3::from(camera.world_to_camera.matrix3).transpose(),
            eye: camera.centre(),
            limits: [
                widened(camera.width, camera.cx, camera.fx),
                widened(camera.height, camera.cy, camera.fy),
            ],
            grid: tile_grid(camera.width, camera.height),
        }
    }

    /// Gaussian `i` of `gaussians` on the image, or none when it is culled,
    /// too faint to add anything, or touches no tile.
    pub fn project(&self, gaussians: &Gaussians, i: usize) -> Option<Projected> {
        let camera = &self.camera;
        let opacity = gaussians.opacities[i];
        if opacity < crate::blend::ALPHA_FLOOR {
            return None;
        }
        let t = camera
            .world_to_camera
            .transform_point3(gaussians.positions[i]);
        if t.z <= self.near {
            return None;
        }
        let rotation = Mat3::from_quat(gaussians.rotations[i]);
        let m = rotation * Mat3::from_diagonal(gaussians.scales[i]);
        let cov3 = m * m.transpose();

        let [(x_low, x_high), (y_low, y_high)] = self.limits;
        let tx = (t.x / t.z).clamp(x_low, x_high) * t.z;
        let ty = (t.y / t.z).clamp(y_low, y_high) * t.z;
        let z2 = t.z * t.z;
        let j0 = Vec3::new(camera.fx / t.z, 0.0, -camera.fx * tx / z2);
        let j1 = Vec3::new(0.0, camera.fy / t.z, -camera.fy * ty / z2);
        let r0 = self.rotation_t * j0;
        let r1 = self.rotation_t * j1;
        let a = r0.dot(cov3 * r0) + LOW_PASS;
        let b = r0.dot(cov3 * r1);
        let c = r1.dot(cov3 * r1) + LOW_PASS;
        let det = a * c - b * b;
        if det == 0.0 {
            return None;
        }
        let conic = [c / det, -b / det, a / det];
        let mid = 0.5 * (a + c);
        let lambda = mid + (mid * mid - det).max(0.1).sqrt();
        let radius = (3.0 * lambda.sqrt()).ceil();
        let centre = Vec2::new(
            camera.fx * t.x / t.z + camera.cx,
            camera.fy * t.y / t.z + camera.cy,
        );
        let tiles = touched(centre, radius, self.grid);
        if tiles[0] == tiles[1] || tiles[2] == tiles[3] {
            return None;
        }
        // alpha >= 1/255 needs the squared Mahalanobis distance at most
        // 2 ln(255 opacity); its ellipse's half height, one pixel more.
        let mahalanobis = 2.0 * (opacity / crate::blend::ALPHA_FLOOR).ln();
        let reach = (mahalanobis * c).sqrt() + 1.0;
        let direction = (gaussians.positions[i] - self.eye).normalize();
        Some(Projected {
            centre,
            conic,
            opacity,
            depth: t.z,
            colour: sh::colour(gaussians.degree, gaussians.sh_of(i), direction),
            tiles,
            reach,
        })
    }
}

/// The tiles a square of half-side `radius` about `centre` touches, in a
/// grid of `grid` tiles: [first column, past the last, first row, past the last].
fn touched(centre: Vec2, radius: f32, grid: (usize, usize)) -> [u32; 4] {
    let tile = TILE as f32;
    let span = |low: f32, high: f32, count: usize| {
        let clamp = |v: f32| v.floor().clamp(0.0, count as f32) as u32;
        (clamp(low / tile), clamp((high + tile - 1.0) / tile))
    };
    let (x0, x1) = span(centre.x - radius, centre.x + radius, grid.0);
    let (y0, y1) = span(centre.y - radius, centre.y + radius, grid.1);
    [x0, x1, y0, y1]
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn one(position: Vec3, scale: Vec3) -> Gaussians {
        let mut g = Gaussians::new(0);
        g.push(position, scale, Quat::IDENTITY, 0.8, &[0.0; 3]);
        g
    }

    fn camera() -> Camera {
        Camera::looking_at(Vec3::new(0.0, 0.0, 2.0), Vec3::ZERO, Vec3::Y, 100.0, 64, 48)
    }

    #[test]
    fn an_isotropic_gaussian_projects_to_a_circle_of_its_scale_in_pixels() {
        let g = one(Vec3::ZERO, Vec3::splat(0.02));
        let p = Projector::new(&camera(), NEAR).project(&g, 0).unwrap();
        // f s / z = 100 * 0.02 / 2 = 1 pixel: variance 1 + 0.3.
        assert!((p.centre - Vec2::new(31.5, 23.5)).length() < 1e-4);
        assert!((1.0 / p.conic[0] - 1.3).abs() < 1e-4, "{:?}", p.conic);
        assert!(p.conic[1].abs() < 1e-6);
        assert_eq!(p.depth, 2.0);
        // 3 sqrt(1.3 + sqrt(0.1)) = 3.86, rounded up.
        let lambda = 1.3f32 + 0.1f32.sqrt();
        assert_eq!(
            p.tiles,
            touched(p.centre, (3.0 * lambda.sqrt()).ceil(), tile_grid(64, 48))
        );
        assert_eq!(p.tiles, [1, 3, 1, 2]);
    }

    #[test]
    fn gaussians_behind_the_near_plane_or_off_the_image_are_culled() {
        let behind = one(Vec3::new(0.0, 0.0, 1.85), Vec3::splat(0.02));
        assert!(
            Projector::new(&camera(), NEAR)
                .project(&behind, 0)
                .is_none()
        );
        let aside = one(Vec3::new(5.0, 0.0, 0.0), Vec3::splat(0.02));
        assert!(Projector::new(&camera(), NEAR).project(&aside, 0).is_none());
    }
}
