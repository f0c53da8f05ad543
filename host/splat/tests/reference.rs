//! The renderer against a NumPy implementation of the same equations that
//! shares none of its code (tests/python/splat_reference.py), on random
//! scenes: anisotropic Gaussians of SH degree 0 and 3, some behind the
//! camera, many straddling tiles. Needs Python with NumPy
//! (`DEFORMGEN_PYTHON`, else `python3`).

use deformgen_splat::synthetic::scene;
use deformgen_splat::{Backdrop, Camera, RenderSettings, render, write_ply};
use glam::Vec3;
use std::path::Path;
use std::process::Command;

const WIDTH: usize = 150;
const HEIGHT: usize = 100;

fn python() -> String {
    std::env::var("DEFORMGEN_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// The NumPy image of the PLY and camera files in `dir`.
fn reference(dir: &Path) -> Vec<f64> {
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/python/splat_reference.py");
    let out = dir.join("reference.npy");
    let status = Command::new(python())
        .arg(&script)
        .arg(dir.join("scene.ply"))
        .arg(dir.join("camera.json"))
        .arg(WIDTH.to_string())
        .arg(HEIGHT.to_string())
        .arg(&out)
        .status()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}; set DEFORMGEN_PYTHON", python()));
    assert!(status.success(), "the NumPy reference failed");
    let bytes = std::fs::read(&out).unwrap();
    // A version-1 .npy of little-endian float64: the header's length at 8.
    let header = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    bytes[10 + header..]
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap()))
        .collect()
}

#[test]
fn random_scenes_match_a_numpy_implementation_of_the_method() {
    let camera = Camera::looking_at(
        Vec3::new(0.3, -1.6, 0.9),
        Vec3::new(0.0, 0.0, 0.0),
        Vec3::Z,
        120.0,
        WIDTH,
        HEIGHT,
    );
    for (n, degree) in [
        (1_000, 0),
        (1_000, 3),
        (10_000, 3),
        (100_000, 0),
        (100_000, 3),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let mut g = scene(
            n,
            degree,
            Vec3::new(0.8, 0.6, 1.35),
            n as u64 + degree as u64,
        );
        // A few behind the camera and between it and its near plane.
        let mut near = scene(n / 100, degree, Vec3::splat(0.3), 1);
        let eye = camera.centre();
        for (p, s) in near.positions.iter_mut().zip(&mut near.scales) {
            *p += eye;
            *s *= 0.05;
        }
        g.extend(&near);
        let behind = g
            .positions
            .iter()
            .filter(|&&p| camera.world_to_camera.transform_point3(p).z <= 0.2)
            .count();
        assert!(behind > n / 400, "{behind} Gaussians behind the near plane");
        write_ply(&dir.path().join("scene.ply"), &g).unwrap();
        std::fs::write(
            dir.path().join("camera.json"),
            serde_json::to_string(&camera.file()).unwrap(),
        )
        .unwrap();
        // The file as written, read back, is what both render.
        let (read, _) = deformgen_splat::read_ply(&dir.path().join("scene.ply")).unwrap();
        let camera = Camera::read(&dir.path().join("camera.json"), WIDTH, HEIGHT).unwrap();
        let ours = render(
            &[&read],
            &camera,
            Backdrop::Colour([0.0; 3]),
            RenderSettings::default(),
        )
        .unwrap();
        let theirs = reference(dir.path());
        assert_eq!(theirs.len(), ours.rgb.len());
        let mut off = 0;
        let mut worst = 0.0f64;
        for pixel in 0..WIDTH * HEIGHT {
            let diff = (0..3)
                .map(|c| (ours.rgb[3 * pixel + c] as f64 - theirs[3 * pixel + c]).abs())
                .fold(0.0, f64::max);
            worst = worst.max(diff);
            if diff > 1.0 / 255.0 {
                off += 1;
            }
        }
        let share = off as f64 / (WIDTH * HEIGHT) as f64;
        let lit = ours.rgb.iter().filter(|&&v| v > 0.05).count();
        eprintln!(
            "{n} Gaussians, degree {degree}: {off} pixels off by more than 1/255 ({:.3} %), worst {worst:.4}, {lit} channels lit",
            100.0 * share
        );
        assert!(
            lit > ours.rgb.len() / 4,
            "the scene is mostly empty: a weak test"
        );
        assert!(
            share <= 0.001,
            "{n} Gaussians, degree {degree}: {off} pixels off (worst {worst})"
        );
    }
}
