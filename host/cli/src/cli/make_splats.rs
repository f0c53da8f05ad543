//! `deformgen make-splats`: the splat assets of a task's scene, made from
//! its own geometry (render/splat_assets.rs): the background, fixtures and
//! object under `OUT/<task>/`, the robot's parts under `OUT/<task>/robot/`.
//! `assets/splats/make.sh` makes the bundled ones so.

use clap::Args;
use std::path::PathBuf;

use crate::error::chain;
use crate::render::splat_assets::{scene_splats, write_scene_splats};
use crate::task::spec::Task;

/// Options of `make-splats`.
#[derive(Debug, Args)]
pub struct MakeSplatsArgs {
    /// Task name (a file in `<assets>/tasks/`) or a task file's path.
    #[arg(long)]
    task: String,
    /// Folder the PLY files are written under (`assets/splats` for the bundled ones).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `make-splats`.
pub fn run(assets: &std::path::Path, args: &MakeSplatsArgs) -> Result<(), String> {
    let task = Task::from_file(&super::task_path(assets, &args.task)).map_err(|e| chain(&e))?;
    let splats = scene_splats(&task).map_err(|e| chain(&e))?;
    let written = write_scene_splats(&splats, &args.out, &task.spec.name).map_err(|e| chain(&e))?;
    let mut bytes = 0;
    for (path, count) in &written {
        bytes += std::fs::metadata(path).map_or(0, |m| m.len());
        println!("{count:>8} Gaussians  {}", path.display());
    }
    let total: usize = written.iter().map(|(_, count)| count).sum();
    println!(
        "{total} Gaussians in {} files, {:.1} MB, for task {}",
        written.len(),
        bytes as f64 / 1e6,
        task.spec.name
    );
    Ok(())
}
