//! `deformgen bench render`: images per second of the Gaussian splatting
//! renderer, with the median time of each stage (projection, binning,
//! sorting, blending), on random scenes (a translucent cloud, or a shell
//! of opaque surface Gaussians) of a given size or on a 3DGS PLY from a
//! camera file, at each SIMD level asked.

use clap::{Args, ValueEnum};
use std::path::PathBuf;
use std::time::Duration;

use super::parse_size;
use crate::error::chain;
use crate::render::splat::blend::Lanes;
use crate::render::splat::synthetic;
use crate::render::splat::{
    Backdrop, Camera, Gaussians, RenderSettings, StageTimes, read_ply, render_timed,
};
use glam::Vec3;

/// Options of `bench render`.
#[derive(Debug, Args)]
pub struct RenderBenchArgs {
    /// Random scenes of this many Gaussians (repeatable; default 30000 and
    /// 300000), SH degree 3, seen from a fixed camera.
    #[arg(long)]
    gaussians: Vec<usize>,
    /// The random scenes' layout: `cloud` (translucent Gaussians filling a
    /// box, the worst case) or `shell` (flat, mostly opaque ones covering a
    /// sphere twice, as a scan's surfaces do); both when absent.
    #[arg(long, value_enum)]
    scene: Option<Layout>,
    /// A 3DGS PLY to render instead (with `--camera`).
    #[arg(long, requires = "camera")]
    splats: Option<PathBuf>,
    /// With `--splats`: the camera JSON (fx, fy, cx, cy, world_to_camera).
    #[arg(long, requires = "splats")]
    camera: Option<PathBuf>,
    /// Image size WIDTHxHEIGHT.
    #[arg(long, value_parser = parse_size, default_value = "848x480")]
    size: (usize, usize),
    /// Timed images per scene and level.
    #[arg(long, default_value_t = 10)]
    frames: usize,
    /// Untimed images first.
    #[arg(long, default_value_t = 1)]
    warmup: usize,
    /// SIMD level of the blending: `baseline`, `avx2` or `all` (every one
    /// this CPU has); default: the widest.
    #[arg(long, value_enum)]
    lanes: Option<LanesChoice>,
}

/// The random scenes' layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Layout {
    /// Translucent Gaussians filling a box.
    Cloud,
    /// Flat, mostly opaque Gaussians covering a sphere.
    Shell,
}

/// The SIMD levels to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum LanesChoice {
    /// The target's baseline (SSE2, NEON).
    Baseline,
    /// AVX2.
    Avx2,
    /// Every level this CPU has.
    All,
}

/// The levels `choice` names, each one this CPU has.
fn levels(choice: Option<LanesChoice>) -> Result<Vec<Lanes>, String> {
    let all = [Lanes::Baseline, Lanes::Avx2];
    let chosen: Vec<Lanes> = match choice {
        None => vec![Lanes::widest()],
        Some(LanesChoice::All) => all.into_iter().filter(|l| l.available()).collect(),
        Some(LanesChoice::Baseline) => vec![Lanes::Baseline],
        Some(LanesChoice::Avx2) => vec![Lanes::Avx2],
    };
    match chosen.iter().find(|l| !l.available()) {
        Some(missing) => Err(format!("--lanes: this CPU has no {missing:?}")),
        None => Ok(chosen),
    }
}

/// The median of `values`.
fn median(mut values: Vec<Duration>) -> Duration {
    values.sort();
    values[values.len() / 2]
}

/// Runs `bench render`.
pub fn run(args: &RenderBenchArgs) -> Result<(), String> {
    let lanes = levels(args.lanes)?;
    let (width, height) = args.size;
    let mut scenes: Vec<(String, Gaussians, Camera)> = Vec::new();
    if let (Some(splats), Some(camera)) = (&args.splats, &args.camera) {
        let (gaussians, _) = read_ply(splats).map_err(|e| chain(&e))?;
        let camera = Camera::read(camera, width, height).map_err(|e| chain(&e))?;
        scenes.push((splats.display().to_string(), gaussians, camera));
    } else {
        let counts = if args.gaussians.is_empty() {
            vec![30_000, 300_000]
        } else {
            args.gaussians.clone()
        };
        let focal = 0.7 * width as f32;
        let camera = Camera::looking_at(
            Vec3::new(0.3, -1.6, 0.9),
            Vec3::ZERO,
            Vec3::Z,
            focal,
            width,
            height,
        );
        let layouts = match args.scene {
            None => vec![Layout::Cloud, Layout::Shell],
            Some(layout) => vec![layout],
        };
        for layout in layouts {
            for &n in &counts {
                let (name, gaussians) = match layout {
                    Layout::Cloud => ("cloud", synthetic::scene(n, 3, Vec3::new(0.8, 0.6, 0.5), 1)),
                    Layout::Shell => ("shell", synthetic::shell(n, 3, 0.6, 1)),
                };
                scenes.push((format!("{name} {n}"), gaussians, camera));
            }
        }
    }
    println!(
        "scene               gaussians  lanes     images/s  ms/image  projection  binning  sorting  blending   (medians, {width}x{height}, {} threads)",
        rayon::current_num_threads()
    );
    for (name, gaussians, camera) in &scenes {
        for &level in &lanes {
            let settings = RenderSettings { lanes: level };
            let mut runs: Vec<(Duration, StageTimes)> = Vec::new();
            for i in 0..args.warmup + args.frames.max(1) {
                let started = std::time::Instant::now();
                let (_, times) =
                    render_timed(gaussians, camera, Backdrop::Colour([0.0; 3]), settings)
                        .map_err(|e| chain(&e))?;
                if i >= args.warmup {
                    runs.push((started.elapsed(), times));
                }
            }
            let total = median(runs.iter().map(|r| r.0).collect());
            let stage = |f: fn(&StageTimes) -> Duration| {
                median(runs.iter().map(|r| f(&r.1)).collect()).as_secs_f64() * 1e3
            };
            println!(
                "{name:<18}  {:>9}  {:<8}  {:>8.1}  {:>8.1}  {:>10.1}  {:>7.1}  {:>7.1}  {:>8.1}",
                gaussians.len(),
                format!("{level:?}").to_lowercase(),
                1.0 / total.as_secs_f64(),
                total.as_secs_f64() * 1e3,
                stage(|t| t.projection),
                stage(|t| t.binning),
                stage(|t| t.sorting),
                stage(|t| t.blending),
            );
        }
    }
    Ok(())
}
