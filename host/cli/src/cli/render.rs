//! `deformgen render`: both cameras' images of one frame of a demonstration
//! in its task's scene, as `front.png` and `wrist.png`; or a 3DGS PLY alone
//! from a camera file (`--splats`, in `render_splats.rs`).

use crate::error::chain;
use clap::Args;
use std::path::{Path, PathBuf};

use super::parse_size;
use super::png::{write_depth_png, write_rgb_png};
use crate::episode::scene::Scene;
use crate::pipeline::record_episode::settle;
use crate::render::raster::Image;
use crate::render::{RenderOptions, RenderState, Renderer, RendererKind};
use crate::sim::body::ParticleState;
use crate::sim::particle_file::{read_particles, read_trajectory};
use crate::sim::simulator::{Simulator, SimulatorConfig};
use crate::task::spec::Task;

/// Options of `render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long, required_unless_present = "splats", conflicts_with = "splats")]
    task: Option<String>,
    /// Render a 3DGS PLY (the layout 3D Gaussian splatting writes) alone
    /// instead of a task's scene, from `--camera` at `--size`, as `rgb.png`
    /// and `depth.png` (16-bit, millimetres, 0 where nothing is drawn).
    #[arg(long, requires_all = ["camera", "size"], conflicts_with_all = ["demo", "state", "trajectory", "frame", "settle", "depth"])]
    splats: Option<PathBuf>,
    /// With `--splats`: the camera, a JSON file of `fx`, `fy`, `cx`, `cy`
    /// (pixels) and `world_to_camera` (4 x 4, row-major; OpenCV's axes: x
    /// right, y down, z forward; pixel (i, j) is sampled at u = i, v = j).
    #[arg(long, requires = "splats")]
    camera: Option<PathBuf>,
    /// With `--splats`: the background colour R,G,B, each in 0..1 (default black).
    #[arg(long, requires = "splats", value_parser = super::render_splats::parse_colour)]
    background: Option<[f32; 3]>,
    /// Demonstration file (default: `<assets>/demos/<task>.json`).
    #[arg(long)]
    demo: Option<PathBuf>,
    /// Start from this state file (N x 3, the object's order) instead of the demonstration's first frame.
    #[arg(long)]
    state: Option<PathBuf>,
    /// Execute this trajectory (T x 8 `.npy`) instead of the demonstration's commands.
    #[arg(long)]
    trajectory: Option<PathBuf>,
    /// Frames to settle under the first command before frame 0 (`generate` settles 30).
    #[arg(long, default_value_t = 0)]
    settle: usize,
    /// Frame to show (0: before the first command).
    #[arg(long, default_value_t = 0)]
    frame: usize,
    /// Image size WIDTHxHEIGHT (default: the cameras').
    #[arg(long, value_parser = parse_size)]
    size: Option<(usize, usize)>,
    /// How the images are drawn: `splat` (the task's 3D Gaussian splats,
    /// the default where the task has splat assets) or `flat`.
    #[arg(long = crate::experiment::commands::flag::RENDERER, value_parser = super::named_choice::named::<RendererKind>(), conflicts_with = "splats")]
    renderer: Option<RendererKind>,
    /// Also write each camera's depth as a 16-bit PNG in millimetres (0 where nothing is drawn).
    #[arg(long)]
    depth: bool,
    /// Folder the PNG files are written to.
    #[arg(long)]
    out: PathBuf,
}

/// Writes `image` as a PNG file at `path`, atomically.
fn write_png(path: &Path, image: &Image) -> Result<(), String> {
    write_rgb_png(path, (image.width, image.height), &image.rgb)
}

/// `task`'s scene from `state`, settled `settle_frames` frames under the
/// first of `commands` and then stepped through its first `frame`, with
/// `renderer`'s state carried along from the first (as an episode's images
/// are); with the simulator, to go on.
pub(super) fn scene_at(
    task: &Task,
    state: ParticleState,
    commands: &[[f32; 8]],
    (settle_frames, frame): (usize, usize),
    renderer: &Renderer,
) -> Result<(Scene, Simulator, RenderState), String> {
    let mut scene = Scene::new(task, state).map_err(|e| chain(&e))?;
    let mut simulator =
        Simulator::new(SimulatorConfig::new(task.spec.integrator, 1)).map_err(|e| chain(&e))?;
    if let Some(first) = commands.first() {
        settle(&mut scene, &mut simulator, first, settle_frames)
            .map_err(|(frame, e)| format!("settling frame {frame}: {e}"))?;
    }
    let mut carried = renderer.start(&scene).map_err(|e| chain(&e))?;
    for (frame, command) in commands[..frame].iter().enumerate() {
        scene
            .step(&mut simulator, command)
            .map_err(|e| format!("command of frame {frame}: {e}"))?;
        renderer.follow(&mut carried, &scene);
    }
    Ok((scene, simulator, carried))
}

/// Runs `render`.
pub fn run(assets: &Path, args: &RenderArgs) -> Result<(), String> {
    if let Some(splats) = &args.splats {
        // clap holds --camera and --size to --splats, and --task out.
        let (Some(camera), Some(size)) = (&args.camera, args.size) else {
            return Err("--splats needs --camera and --size".into());
        };
        let background = args.background.unwrap_or([0.0; 3]);
        return super::render_splats::run(splats, camera, size, background, &args.out);
    }
    let Some(task_name) = &args.task else {
        return Err("give --task, or --splats with --camera and --size".into());
    };
    let (task, demo, demo_file) =
        super::load_task_and_demo(assets, task_name, args.demo.as_deref())?;
    let commands = match &args.trajectory {
        Some(path) => read_trajectory(path).map_err(|e| chain(&e))?,
        None => demo.commands.clone(),
    };
    if args.frame > commands.len() {
        return Err(format!(
            "--frame {} is past the trajectory's {} frames",
            args.frame,
            commands.len()
        ));
    }
    let state = match &args.state {
        Some(path) => task
            .body
            .state_from_original_order(&read_particles(path).map_err(|e| chain(&e))?)
            .map_err(|e| format!("{}: {e}", path.display()))?,
        None => demo
            .initial_state_for(&demo_file, &task.spec.name, &task.body)
            .map_err(|e| chain(&e))?,
    };
    let renderer = Renderer::new(
        &task,
        RenderOptions {
            size: args.size,
            depth: args.depth,
            kind: RendererKind::for_task(args.renderer, &task),
        },
    )
    .map_err(|e| chain(&e))?;
    let (scene, _, mut state) = scene_at(
        &task,
        state,
        &commands,
        (args.settle, args.frame),
        &renderer,
    )?;
    let images = renderer.render(&mut state, &scene);
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create {}: {e}", args.out.display()))?;
    for (name, image) in [("front", &images.front), ("wrist", &images.wrist)] {
        write_png(&args.out.join(format!("{name}.png")), image)?;
        if let Some(depth) = &image.depth {
            let path = args.out.join(format!("{name}_depth.png"));
            write_depth_png(&path, (image.width, image.height), depth)?;
        }
    }
    println!(
        "rendered frame {} at {}x{} into {}",
        args.frame,
        images.front.width,
        images.front.height,
        args.out.display()
    );
    Ok(())
}
