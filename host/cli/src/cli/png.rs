//! The PNG files the `render` command writes: RGB images and 16-bit depth
//! in millimetres, each written atomically.

use crate::error::chain;
use std::path::Path;

/// Writes `rgb` (3 bytes a pixel, row by row, of an image of `size`) as a
/// PNG file at `path`, atomically.
pub(crate) fn write_rgb_png(path: &Path, size: (usize, usize), rgb: &[u8]) -> Result<(), String> {
    let buffer = image::RgbImage::from_raw(size.0 as u32, size.1 as u32, rgb.to_vec())
        .ok_or("the image buffer does not match its size")?;
    write_image(path, image::DynamicImage::ImageRgb8(buffer))
}

/// Writes `depth` (metres, of an image of `size`) as a 16-bit PNG of
/// millimetres, 0 where infinite.
pub(crate) fn write_depth_png(
    path: &Path,
    size: (usize, usize),
    depth: &[f32],
) -> Result<(), String> {
    let millimetres: Vec<u16> = depth
        .iter()
        .map(|d| {
            if d.is_finite() {
                (d * 1000.0).round().clamp(1.0, 65535.0) as u16
            } else {
                0
            }
        })
        .collect();
    let buffer: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(size.0 as u32, size.1 as u32, millimetres)
            .ok_or("the depth buffer does not match its size")?;
    write_image(path, image::DynamicImage::ImageLuma16(buffer))
}

/// Writes `image` as a PNG file at `path`, atomically.
fn write_image(path: &Path, image: image::DynamicImage) -> Result<(), String> {
    crate::io::atomic::write_atomically(path, |w| {
        image
            .write_to(w, image::ImageOutputFormat::Png)
            .map_err(std::io::Error::other)
    })
    .map_err(|e| chain(&e))
}
