//! `deformgen render --splats`: a 3DGS PLY alone, from a camera given as
//! JSON, as `rgb.png` and `depth.png` (16-bit, millimetres), so that a scan
//! can be checked before it is used and the renderer compared with others.

use crate::error::chain;
use std::path::Path;

use super::png::{write_depth_png, write_rgb_png};
use crate::render::splat::{Backdrop, Camera, RenderSettings, read_ply, render};

/// Renders the Gaussians in `splats` as the camera in `camera` sees them at
/// `size` over `background`, into `out`; nothing is written when an input
/// is refused.
pub fn run(
    splats: &Path,
    camera: &Path,
    size: (usize, usize),
    background: [f32; 3],
    out: &Path,
) -> Result<(), String> {
    let (gaussians, repairs) = read_ply(splats).map_err(|e| chain(&e))?;
    let camera = Camera::read(camera, size.0, size.1).map_err(|e| chain(&e))?;
    let image = render(
        &[&gaussians],
        &camera,
        Backdrop::Colour(background),
        RenderSettings::default(),
    )
    .map_err(|e| chain(&e))?;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    write_rgb_png(&out.join("rgb.png"), size, &image.rgb8())?;
    write_depth_png(&out.join("depth.png"), size, &image.depth)?;
    if repairs.normalised > 0 {
        eprintln!(
            "{}: {} rotations were not unit quaternions and were normalised",
            splats.display(),
            repairs.normalised
        );
    }
    println!(
        "rendered {} Gaussians (SH degree {}) at {}x{} into {}",
        gaussians.len(),
        gaussians.degree,
        size.0,
        size.1,
        out.display()
    );
    Ok(())
}

/// Reads `R,G,B`, each in 0..1.
pub fn parse_colour(text: &str) -> Result<[f32; 3], String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            format!("`{text}` is not R,G,B (three numbers in 0..1, say 1,1,1 for white)")
        })?;
    match values[..] {
        [r, g, b] if values.iter().all(|v| (0.0..=1.0).contains(v)) => Ok([r, g, b]),
        _ => Err(format!(
            "`{text}` is not R,G,B (three numbers in 0..1, say 1,1,1 for white)"
        )),
    }
}
