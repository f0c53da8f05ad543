//! `deformgen bench render`: images per second of the Gaussian splatting
//! renderer, with the median time of each stage (projection, binning,
//! sorting, blending), on random scenes (a translucent cloud, or a shell
//! of opaque surface Gaussians) of a given size or on a 3DGS PLY from a
//! camera file, at each SIMD level asked.

use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};
use std::time::Duration;

use super::parse_size;
use crate::error::chain;
use crate::pipeline::record_episode::SETTLE_FRAMES;
use crate::render::splat::blend::Lanes;
use crate::render::splat::synthetic;
use crate::render::splat::{
    Backdrop, Camera, Gaussians, RenderSettings, StageTimes, read_ply, render_timed,
};
use crate::render::{RenderOptions, Renderer, RendererKind};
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
    /// A task's scene to render instead, as `generate` films it: its splat
    /// assets, both cameras, frame after frame of its demonstration from
    /// `--frame` (each timed frame is stepped first, untimed, so the
    /// object's Gaussians follow its particles as in an episode).
    #[arg(long, conflicts_with_all = ["splats", "gaussians", "scene"])]
    task: Option<String>,
    /// With `--task`: the demonstration's frame the timing starts at.
    #[arg(long, requires = "task", default_value_t = 150)]
    frame: usize,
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

/// The median of each stage of `runs`, in milliseconds.
fn stage_medians(runs: &[StageTimes]) -> [f64; 4] {
    let stage =
        |f: fn(&StageTimes) -> Duration| median(runs.iter().map(f).collect()).as_secs_f64() * 1e3;
    [
        stage(|t| t.projection),
        stage(|t| t.binning),
        stage(|t| t.sorting),
        stage(|t| t.blending),
    ]
}

/// `bench render --task`: both cameras of the task's scene, frame after frame.
fn task_scene(assets: &Path, task_name: &str, args: &RenderBenchArgs) -> Result<(), String> {
    let (task, demo, demo_file) = super::load_task_and_demo(assets, task_name, None)?;
    let renderer = Renderer::new(
        &task,
        RenderOptions {
            size: Some(args.size),
            depth: false,
            kind: RendererKind::Splat,
        },
    )
    .map_err(|e| chain(&e))?;
    let state = demo
        .initial_state_for(&demo_file, &task.spec.name, &task.body)
        .map_err(|e| chain(&e))?;
    let commands = &demo.commands;
    let frames = args.warmup + args.frames.max(1);
    if args.frame + frames > commands.len() {
        return Err(format!(
            "--frame {} and {frames} frames run past the demonstration's {} frames",
            args.frame,
            commands.len()
        ));
    }
    let (mut scene, mut simulator, mut carried) = super::render::scene_at(
        &task,
        state,
        commands,
        (SETTLE_FRAMES, args.frame),
        &renderer,
    )?;
    let mut totals = Vec::new();
    let mut cameras: [Vec<StageTimes>; 2] = [Vec::new(), Vec::new()];
    for (i, command) in commands[args.frame..args.frame + frames].iter().enumerate() {
        scene
            .step(&mut simulator, command)
            .map_err(|e| format!("command of frame {}: {e}", args.frame + i))?;
        let started = std::time::Instant::now();
        let (_, times) = renderer.render_timed(&mut carried, &scene);
        if i >= args.warmup {
            totals.push(started.elapsed());
            let times = times.expect("a splat renderer times its stages");
            for (k, t) in times.into_iter().enumerate() {
                cameras[k].push(t);
            }
        }
    }
    let total = median(totals);
    println!(
        "task {} from frame {}: {} Gaussians, {}x{}, {} threads; per frame of both cameras (the object carried by its particles, the robot posed, two images):",
        task.spec.name,
        args.frame,
        renderer.gaussians(),
        args.size.0,
        args.size.1,
        rayon::current_num_threads()
    );
    println!(
        "  {:.1} ms, {:.1} camera frames/s",
        total.as_secs_f64() * 1e3,
        2.0 / total.as_secs_f64()
    );
    println!(
        "  camera  projection  binning  sorting  blending   (medians, ms; the cameras run side by side)"
    );
    for (name, runs) in ["front", "wrist"].iter().zip(&cameras) {
        let [p, b, s, bl] = stage_medians(runs);
        println!("  {name:<6}  {p:>10.1}  {b:>7.1}  {s:>7.1}  {bl:>8.1}");
    }
    Ok(())
}

/// Runs `bench render`.
pub fn run(assets: &Path, args: &RenderBenchArgs) -> Result<(), String> {
    if let Some(task) = &args.task {
        return task_scene(assets, task, args);
    }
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
            let settings = RenderSettings {
                lanes: level,
                ..RenderSettings::default()
            };
            let mut runs: Vec<(Duration, StageTimes)> = Vec::new();
            for i in 0..args.warmup + args.frames.max(1) {
                let started = std::time::Instant::now();
                let (_, times) =
                    render_timed(&[gaussians], camera, Backdrop::Colour([0.0; 3]), settings)
                        .map_err(|e| chain(&e))?;
                if i >= args.warmup {
                    runs.push((started.elapsed(), times));
                }
            }
            let total = median(runs.iter().map(|r| r.0).collect());
            let times: Vec<StageTimes> = runs.iter().map(|r| r.1).collect();
            let [projection, binning, sorting, blending] = stage_medians(&times);
            println!(
                "{name:<18}  {:>9}  {:<8}  {:>8.1}  {:>8.1}  {:>10.1}  {:>7.1}  {:>7.1}  {:>8.1}",
                gaussians.len(),
                format!("{level:?}").to_lowercase(),
                1.0 / total.as_secs_f64(),
                total.as_secs_f64() * 1e3,
                projection,
                binning,
                sorting,
                blending,
            );
        }
    }
    Ok(())
}
