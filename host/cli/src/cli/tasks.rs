//! `deformgen tasks`: the bundled tasks.

use crate::error::chain;
use std::path::Path;

use crate::task::spec::{Success, Task};

/// Lists the tasks in `assets/tasks/`, each checked by loading it.
pub fn run(assets: &Path) -> Result<(), String> {
    let dir = assets.join("tasks");
    let entries = std::fs::read_dir(&dir)
        .map_err(|e| format!("cannot list tasks in {}: {e}", dir.display()))?;
    let mut files: Vec<_> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    println!(
        "{:<6} {:>9} {:>8} {:<10} {:<13} description",
        "task", "particles", "springs", "integrator", "success"
    );
    for file in files {
        let task = Task::from_file(&file).map_err(|e| chain(&e))?;
        let success = match task.success {
            Success::RopeRouting(_) => "rope_routing",
            Success::ToyPacking(_) => "toy_packing",
            Success::ClothFolding(_) => "cloth_folding",
        };
        println!(
            "{:<6} {:>9} {:>8} {:<10} {:<13} {}",
            task.spec.name,
            task.body.len(),
            task.body.springs().len(),
            task.spec.integrator.name(),
            success,
            task.spec.description
        );
    }
    Ok(())
}
