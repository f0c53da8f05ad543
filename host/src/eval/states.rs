//! The start states of an evaluation: the demo's own, or those of a
//! perturbation folder (a `perturb` output, or a dataset split's `states/`).

use std::path::Path;

use crate::episode::demo::Demo;
use crate::pipeline::state_index::read_written;
use crate::sim::body::ParticleState;
use crate::sim::particle_file::read_particles;
use crate::task::spec::Task;

/// The word for the demo's own start state.
pub const SOURCE: &str = "source";

/// The states named by `spec`: [`SOURCE`] for the demo's initial state
/// (read from `demo_file`), or a folder holding `index.jsonl` (or a
/// `states/` folder that does), in index order with their indices.
pub fn load_states(
    task: &Task,
    spec: &str,
    demo_file: &Path,
) -> Result<Vec<(u64, ParticleState)>, String> {
    if spec == SOURCE {
        let demo = Demo::from_file(demo_file).map_err(|e| e.to_string())?;
        let state = demo
            .initial_state_for(demo_file, &task.spec.name, &task.body)
            .map_err(|e| e.to_string())?;
        return Ok(vec![(0, state)]);
    }
    let given = Path::new(spec);
    let dir = match given.join("index.jsonl").is_file() {
        true => given.to_path_buf(),
        false => given.join("states"),
    };
    let index = read_written(&dir).map_err(|e| {
        format!(
            "--states {spec}: no state index ({e}); give a folder written by `perturb`, a dataset split with a states/ folder, or `{SOURCE}`"
        )
    })?;
    let mut states = Vec::new();
    for (i, entry) in index {
        let Some(file) = entry.file else { continue };
        let path = dir.join(&file);
        let positions = read_particles(&path).map_err(|e| e.to_string())?;
        let state = task
            .body
            .state_from_original_order(&positions)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        states.push((i, state));
    }
    if states.is_empty() {
        return Err(format!("--states {spec}: the index lists no written state"));
    }
    Ok(states)
}
