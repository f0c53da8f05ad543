//! For tests: a moved object's image against the image of the unmoved
//! object from the camera moved back, which must be the same.

use glam::Affine3A;

use crate::camera::Camera;
use crate::gaussians::Gaussians;
use crate::render::{Backdrop, RenderSettings, render};

/// Channels of `moved` seen by `camera` that are more than 1 off those of
/// `original` seen by `camera` moved back by `motion`, and channels lit
/// (over 20) in the first image, of the channels in all.
pub fn channels_off(
    moved: &Gaussians,
    original: &Gaussians,
    camera: &Camera,
    motion: Affine3A,
) -> (usize, usize, usize) {
    let moved_back = Camera {
        world_to_camera: camera.world_to_camera * motion,
        ..*camera
    };
    let draw = |g: &Gaussians, c: &Camera| {
        render(
            &[g],
            c,
            Backdrop::Colour([0.0; 3]),
            RenderSettings::default(),
        )
        .expect("a colour backdrop fits any image")
        .rgb8()
    };
    let a = draw(moved, camera);
    let b = draw(original, &moved_back);
    let off = a
        .iter()
        .zip(&b)
        .filter(|(x, y)| x.abs_diff(**y) > 1)
        .count();
    let lit = a.iter().filter(|&&v| v > 20).count();
    (off, lit, a.len())
}
