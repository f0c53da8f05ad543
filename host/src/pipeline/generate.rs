//! The generate pipeline in one run folder: perturb (the method's
//! strategy) into `states/`, warp (the method's warp, onto each state as
//! the episode's settling leaves it) into `trajectories/`,
//! replay every trajectory with both cameras into `episodes/`, then, for an
//! unsharded run, assemble the datasets. Each stage skips what an earlier,
//! killed run finished; the settings are kept in `generate.json` and a
//! rerun with other settings is refused (one that only raises the top-up's
//! limit extends the run). When the states leave the splits short and the
//! settings allow more states, more are made, as many as the yield so far
//! says are needed, until the splits are filled or the limit is reached.

use super::preset::{HostChoices, Preset};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;
use thiserror::Error;

use super::assemble::{
    AssembleConfig, AssembleError, Assembled, Format, STAGES_FILE, STATES_DIR, TRAJECTORIES_DIR,
    assemble, read_stage_times,
};
use super::perturb::Source;
use super::perturb_run::{RunConfig, RunError, Shard, check_count, run as perturb_run};
use super::progress::{Progress, ProgressSink};
use super::record_episode::{
    EpisodeJob, RecordError, RecordSettings, record_episode, settled_state,
};
use super::reference_check::{
    CheckError, CheckJob, CheckSpec, check_episodes, chosen, read_checked,
};
use super::state_index::INDEX_FILE;
use super::synthesis::Method;
use super::warp_run::{WarpJob, WarpRunError, read_warped, trajectory_file, warp_states};
use super::work_queue::drain;
use crate::episode::demo::Demo;
use crate::io::atomic::{WriteError, write_json};
use crate::plugin::hot_swap::HotPlugin;
use crate::record::staged::{StageError, read_staged, remove_partial};
use crate::render::{Cameras, RendererKind};
use crate::sim::body::{BodyError, ParticleState};
use crate::sim::particle_file::{ParticleFileError, read_particles, read_trajectory};
use crate::sim::simulator::{Simulator, SimulatorConfig, SimulatorError};
use crate::task::spec::Task;

/// A method of the paper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GenerateMethod {
    /// DeformGen: dynamics states, deformation-field warping.
    Dg,
    /// DG*: dynamics states, local rigid transfer.
    DgStar,
    /// SoftMimicGen*: rigid grid states, deformation-field warping.
    SmgStar,
    /// The source demonstration alone.
    Src,
}

impl crate::names::Named for GenerateMethod {
    const ALL: &'static [Self] = &[Self::Dg, Self::DgStar, Self::SmgStar, Self::Src];

    fn name(self) -> &'static str {
        match self {
            Self::Dg => "dg",
            Self::DgStar => "dg-star",
            Self::SmgStar => "smg-star",
            Self::Src => "src",
        }
    }

    fn help(self) -> &'static str {
        match self {
            Self::Dg => "DeformGen: dynamics states, deformation-field warping",
            Self::DgStar => "DG*: dynamics states, local rigid transfer",
            Self::SmgStar => "SoftMimicGen*: rigid grid states, deformation-field warping",
            Self::Src => "The source demonstration alone",
        }
    }
}

impl GenerateMethod {
    /// The perturbation plugin, none for `src`.
    pub fn strategy(self) -> Option<&'static str> {
        match self {
            Self::Dg | Self::DgStar => Some("dynamics"),
            Self::SmgStar => Some("rigid-grid"),
            Self::Src => None,
        }
    }

    /// The warp plugin, none for `src`.
    pub fn warp(self) -> Option<&'static str> {
        match self {
            Self::Dg | Self::SmgStar => Some("field"),
            Self::DgStar => Some("local-rigid"),
            Self::Src => None,
        }
    }
}

/// The settings of a run, kept in `generate.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerateConfig {
    /// The task's name.
    pub task: String,
    /// The method.
    pub method: GenerateMethod,
    /// The synthesis preset.
    pub preset: Preset,
    /// States `0..states` before sharding.
    pub states: u64,
    /// Successes for the training split.
    pub train: usize,
    /// Successes for the test split.
    pub test: usize,
    /// Seed of state 0 (the task's when `None`).
    pub seed: Option<u64>,
    /// This run's share, `(index, count)`.
    pub shard: (u64, u64),
    /// Dataset formats.
    pub formats: Vec<Format>,
    /// Image size (the cameras' when `None`).
    pub size: Option<(usize, usize)>,
    /// The cameras rendered (runs made before the choice rendered both).
    #[serde(default)]
    pub cameras: Cameras,
    /// How the images are drawn (runs made before the choice were flat-shaded).
    #[serde(default)]
    pub renderer: RendererKind,
    /// The perturbation plugin, when not the method's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strategy: Option<String>,
    /// The warp plugin, when not the method's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warp: Option<String>,
    /// States `0..max_states` at most when topping up short splits (no
    /// top-up when `None`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_states: Option<u64>,
    /// The share of episodes executed again with a reference integrator.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check: Option<CheckSpec>,
}

impl GenerateConfig {
    /// This run's share of the states.
    pub fn share(&self) -> Shard {
        Shard {
            index: self.shard.0,
            count: self.shard.1,
        }
    }

    /// The most states the run may make.
    pub fn state_limit(&self) -> u64 {
        self.max_states.unwrap_or(self.states)
    }

    /// Refuses a top-up limit the run cannot use.
    fn check_limit(&self) -> Result<(), GenerateError> {
        let Some(max) = self.max_states else {
            return Ok(());
        };
        let refuse = |why: String| Err(GenerateError::Settings(why));
        check_count(max)?;
        if self.method == GenerateMethod::Src {
            return refuse(
                "--max-states is for the methods that make states; `src` has one".into(),
            );
        }
        if max < self.states {
            return refuse(format!(
                "--max-states {max} is below --states {}: give at least as many",
                self.states
            ));
        }
        if self.share() != Shard::ALL && max > self.states {
            return refuse("--max-states tops up from the whole run's yield, so a sharded run cannot use it: give the shards --states enough".into());
        }
        Ok(())
    }

    /// Whether `self` is `existing` with a higher (or the same) top-up
    /// limit, and any reference check.
    fn extends(&self, existing: &GenerateConfig) -> bool {
        let same_but_limit = GenerateConfig {
            max_states: existing.max_states,
            check: existing.check,
            ..self.clone()
        };
        same_but_limit == *existing && self.state_limit() >= existing.state_limit()
    }
}

/// How many states to have made in all after `made` gave `successes`, when
/// `needed` are wanted and at most `limit` may be made: the yield so far
/// scaled to what is missing, a tenth more, at least one more (twice as
/// many when none has succeeded yet); `None` when no more are to be made.
pub fn topped_up(made: u64, successes: usize, needed: usize, limit: u64) -> Option<u64> {
    if successes >= needed || made >= limit {
        return None;
    }
    let more = if successes == 0 {
        made.max(1)
    } else {
        let missing = (needed - successes) as f64;
        (missing * made as f64 / successes as f64 * 1.1).ceil() as u64
    };
    Some(made.saturating_add(more.max(1)).min(limit))
}

/// The settings file of a run folder.
pub const CONFIG_FILE: &str = "generate.json";

/// The stage that records episodes, as progress names it.
pub const REPLAY_STAGE: &str = "replay";

/// Why a run stopped.
#[derive(Debug, Error)]
pub enum GenerateError {
    /// The folder holds a run with other settings.
    #[error(
        "{path} holds a run with other settings ({existing}); use another --out, or the same settings to resume"
    )]
    OtherRun {
        /// The settings file.
        path: PathBuf,
        /// Its settings.
        existing: String,
    },
    /// The perturbation stage failed.
    #[error(transparent)]
    Perturb(#[from] RunError),
    /// The synthesis stage failed.
    #[error(transparent)]
    Warp(#[from] WarpRunError),
    /// An episode could not be recorded.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// The datasets could not be assembled.
    #[error(transparent)]
    Assemble(#[from] AssembleError),
    /// A file could not be written.
    #[error(transparent)]
    Write(#[from] WriteError),
    /// A state, trajectory or staged episode of this run could not be read.
    #[error(transparent)]
    Read(#[from] RunReadError),
    /// The settings contradict each other.
    #[error("{0}")]
    Settings(String),
    /// The simulator configuration is invalid.
    #[error(transparent)]
    Simulator(#[from] SimulatorError),
    /// The reference check failed.
    #[error(transparent)]
    Check(#[from] CheckError),
    /// A method other than `src` without its plugins.
    #[error("method {0:?} needs its perturbation and warp plugins")]
    NoPlugins(GenerateMethod),
    /// The run to copy states from holds none.
    #[error(
        "--states-from {}: no states to copy there ({} is missing); give the folder of a generate run",
        from.display(),
        index.display()
    )]
    NoStatesToCopy {
        /// The run given.
        from: PathBuf,
        /// The state index it lacks.
        index: PathBuf,
    },
}

/// Why a file of a run folder could not be read back.
#[derive(Debug, Error)]
pub enum RunReadError {
    /// The demonstration does not fit the task.
    #[error(transparent)]
    Demo(#[from] crate::episode::demo::DemoError),
    /// An index or listing of the run could not be read.
    #[error("{}: {source}", path.display())]
    Listing {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A state or trajectory file is damaged.
    #[error(transparent)]
    File(#[from] ParticleFileError),
    /// A state does not fit the task's object.
    #[error("{}: {source}", path.display())]
    State {
        /// The state file.
        path: PathBuf,
        /// Why.
        source: BodyError,
    },
    /// The staged episodes could not be read.
    #[error(transparent)]
    Staged(#[from] StageError),
}

/// What the run is made from.
pub struct Inputs<'a> {
    /// The task.
    pub task: &'a Task,
    /// The source demonstration.
    pub demo: &'a Demo,
    /// Its file.
    pub demo_file: &'a Path,
    /// The prepared source, with the perturbation plugin (not for `src`).
    pub perturb: Option<(&'a Source, &'a HotPlugin)>,
    /// The warp plugin (not for `src`).
    pub warp: Option<&'a HotPlugin>,
    /// The simulator (its thread count is ignored: one per worker).
    pub simulator: SimulatorConfig,
    /// A run folder whose perturbed states, made from the same inputs with
    /// the same strategy and seeds, are copied instead of made again.
    pub states_from: Option<&'a Path>,
}

/// Checks `out`'s settings file against `config`, or writes it.
fn claim(out: &Path, config: &GenerateConfig) -> Result<(), GenerateError> {
    let path = out.join(CONFIG_FILE);
    if let Ok(text) = std::fs::read_to_string(&path) {
        let existing: Option<GenerateConfig> = serde_json::from_str(&text).ok();
        return match existing {
            Some(existing) if existing == *config => Ok(()),
            Some(existing) if config.extends(&existing) => Ok(write_json(&path, config)?),
            _ => Err(GenerateError::OtherRun {
                path,
                existing: text.split_whitespace().collect::<Vec<_>>().join(" "),
            }),
        };
    }
    std::fs::create_dir_all(out).map_err(|source| WriteError::Io {
        path: out.into(),
        source,
    })?;
    Ok(write_json(&path, config)?)
}

fn add_stage_times(out: &Path, add: super::assemble::StageWallTimes) -> Result<(), GenerateError> {
    let mut times = read_stage_times(out);
    times += add;
    Ok(write_json(&out.join(STAGES_FILE), &times)?)
}

/// The episodes still to record: (state, initial state, commands).
type Todo = Vec<(u64, ParticleState, Vec<[f32; 8]>)>;

/// The start state and commands of the episodes of `out` that `wanted`
/// picks (by state), of those whose trajectory was made.
fn episode_inputs(
    inputs: &Inputs,
    config: &GenerateConfig,
    out: &Path,
    wanted: impl Fn(u64) -> bool,
) -> Result<Todo, GenerateError> {
    let body = &inputs.task.body;
    if config.method == GenerateMethod::Src {
        if !wanted(0) {
            return Ok(Vec::new());
        }
        let state = inputs
            .demo
            .initial_state_for(inputs.demo_file, &inputs.task.spec.name, body)
            .map_err(RunReadError::from)?;
        return Ok(vec![(0, state, inputs.demo.commands.clone())]);
    }
    let listing = |path: PathBuf| move |source| RunReadError::Listing { path, source };
    let index = super::state_index::read_written(&out.join(STATES_DIR))
        .map_err(listing(out.join(STATES_DIR)))?;
    let trajectories = out.join(TRAJECTORIES_DIR);
    let warped = read_warped(&trajectories).map_err(listing(trajectories.clone()))?;
    let mut todo = Vec::new();
    for (&state, entry) in &index {
        // A state whose warp failed has no episode (its line says why).
        if !wanted(state) || !warped.contains_key(&state) {
            continue;
        }
        let file = out
            .join(STATES_DIR)
            .join(entry.file.as_deref().unwrap_or_default());
        let positions = read_particles(&file).map_err(RunReadError::from)?;
        let initial = body
            .state_from_original_order(&positions)
            .map_err(|source| RunReadError::State {
                path: file.clone(),
                source,
            })?;
        let trajectory = trajectories.join(trajectory_file(state));
        let commands = read_trajectory(&trajectory).map_err(RunReadError::from)?;
        todo.push((state, initial, commands));
    }
    Ok(todo)
}

/// Runs the pipeline into `out` with `workers` parallel jobs, telling
/// `progress` of each stage (the strategy's, `warp`, `replay`); states are
/// topped up while the splits are short and the settings allow; the
/// datasets are assembled when the run is not sharded (else by `merge`).
pub fn generate(
    inputs: &Inputs,
    config: &GenerateConfig,
    out: &Path,
    workers: usize,
    progress: ProgressSink,
) -> Result<Option<Assembled>, GenerateError> {
    config.check_limit()?;
    if let Some(spec) = config.check {
        check_job(inputs, config, spec).validate()?;
    }
    if let Some(from) = inputs.states_from {
        let index = from.join(STATES_DIR).join(INDEX_FILE);
        if !index.is_file() {
            return Err(GenerateError::NoStatesToCopy {
                from: from.to_path_buf(),
                index,
            });
        }
    }
    let shard = config.share();
    claim(out, config)?;
    let needed = config.train + config.test;
    let mut states = config.states;
    loop {
        make_episodes(inputs, config, states, out, workers, progress)?;
        let staged = read_staged(out).map_err(RunReadError::from)?;
        let successes = staged.values().filter(|m| m.success).count();
        let Some(more) = topped_up(states, successes, needed, config.state_limit()) else {
            break;
        };
        progress(Progress::note(format!(
            "{successes} of {states} states succeeded, {needed} wanted: topping up to {more} states (at most {})",
            config.state_limit()
        )));
        states = more;
    }
    if let Some(spec) = config.check {
        check_run(inputs, config, spec, out, workers, progress)?;
    }
    if shard != Shard::ALL {
        return Ok(None);
    }
    let assembled = assemble(
        &[out.to_path_buf()],
        out,
        &assemble_config(inputs.task, config),
    )?;
    Ok(Some(assembled))
}

/// The seed that chooses a run's checked episodes: its state 0's.
pub fn check_seed(task: &Task, config: &GenerateConfig) -> u64 {
    config.seed.unwrap_or(task.spec.augmentation.seed_base)
}

fn check_job<'a>(inputs: &Inputs<'a>, config: &GenerateConfig, spec: CheckSpec) -> CheckJob<'a> {
    CheckJob {
        task: inputs.task,
        run: inputs.simulator,
        spec,
        ik_rule: config.preset.ik_rule(),
    }
}

/// Checks the episodes of `out` that `spec` chooses and no earlier run
/// checked, adding the stage's wall time to the run's.
fn check_run(
    inputs: &Inputs,
    config: &GenerateConfig,
    spec: CheckSpec,
    out: &Path,
    workers: usize,
    progress: ProgressSink,
) -> Result<(), GenerateError> {
    let job = check_job(inputs, config, spec);
    let started = Instant::now();
    let staged = read_staged(out).map_err(RunReadError::from)?;
    let states: Vec<u64> = staged.keys().copied().collect();
    let done = read_checked(out)?;
    let wanted = chosen(&states, check_seed(inputs.task, config), spec.fraction);
    let todo = episode_inputs(inputs, config, out, |s| {
        wanted.binary_search(&s).is_ok() && !done.contains_key(&s)
    })?;
    check_episodes(&job, todo, out, workers, progress)?;
    add_stage_times(
        out,
        super::assemble::StageWallTimes {
            check_s: started.elapsed().as_secs_f64(),
            ..Default::default()
        },
    )
}

/// Perturbs states `0..states` (this shard's), warps each, and records
/// their episodes, skipping what is done; adds the stages' wall times to
/// the run's.
fn make_episodes(
    inputs: &Inputs,
    config: &GenerateConfig,
    states: u64,
    out: &Path,
    workers: usize,
    progress: ProgressSink,
) -> Result<(), GenerateError> {
    let shard = config.share();
    let mut times = super::assemble::StageWallTimes::default();
    if config.method != GenerateMethod::Src {
        let ((source, perturb), warp) = inputs
            .perturb
            .zip(inputs.warp)
            .ok_or(GenerateError::NoPlugins(config.method))?;
        let started = Instant::now();
        let run = RunConfig {
            strategy: config.method.strategy().unwrap_or_default().into(),
            count: states,
            out: out.join(STATES_DIR),
            seed_base: config.seed,
            shard,
            workers,
            simulator: inputs.simulator,
            reuse: inputs.states_from.map(|run| run.join(STATES_DIR)),
        };
        perturb_run(source, perturb, &run, progress)?;
        times.perturb_s = started.elapsed().as_secs_f64();
        let started = Instant::now();
        let method = Method::new(
            warp.listed().name(),
            config.preset,
            &inputs.task.spec.warping,
        );
        let one_thread = SimulatorConfig {
            threads: 1,
            ..inputs.simulator
        };
        // A simulator for each state settling at once, kept for the next.
        let idle: Mutex<Vec<Simulator>> = Mutex::new(Vec::new());
        let first = inputs.demo.commands.first().copied().unwrap_or_default();
        let settle = |positions: &[[f32; 3]]| {
            let kept = idle.lock().ok().and_then(|mut idle| idle.pop());
            let mut simulator = match kept {
                Some(simulator) => simulator,
                None => Simulator::new(one_thread).map_err(|e| e.to_string())?,
            };
            let settled = settled_state(inputs.task, positions, &first, &mut simulator);
            if let Ok(mut idle) = idle.lock() {
                idle.push(simulator);
            }
            settled
        };
        let job = WarpJob {
            plugin: warp,
            method: &method,
            label: config.method.warp().unwrap_or_default(),
            warping: &inputs.task.spec.warping,
            demo: &inputs.demo.commands,
            demo_file: inputs.demo_file,
            settle: Some(&settle),
            workers,
            keep_written: true,
        };
        warp_states(
            &job,
            &out.join(STATES_DIR),
            &out.join(TRAJECTORIES_DIR),
            progress,
        )?;
        times.warp_s = started.elapsed().as_secs_f64();
    }
    let started = Instant::now();
    remove_partial(out).map_err(RunReadError::from)?;
    let staged = read_staged(out).map_err(RunReadError::from)?;
    let todo = episode_inputs(inputs, config, out, |s| !staged.contains_key(&s))?;
    let renderer = config
        .cameras
        .renderer(inputs.task, config.size, config.renderer)
        .map_err(GenerateError::Settings)?;
    let settings = RecordSettings {
        mcap: config.formats.contains(&Format::Mcap),
        ik_rule: config.preset.ik_rule(),
    };
    let stage = || REPLAY_STAGE.to_string();
    progress(Progress::Started {
        stage: stage(),
        unit: "episodes",
        total: todo.len() as u64,
    });
    // No more workers than episodes to record.
    let workers = workers.min(todo.len());
    let one_thread = SimulatorConfig {
        threads: 1,
        ..inputs.simulator
    };
    let simulators = Simulator::for_workers(one_thread, workers)?;
    let renderer = renderer.as_ref();
    let recorded = drain(
        todo,
        simulators,
        |simulator, (index, state, commands): (u64, ParticleState, Vec<[f32; 8]>)| {
            let job = EpisodeJob {
                index,
                state,
                commands: &commands,
            };
            let meta = record_episode(inputs.task, renderer, simulator, job, settings, out)?;
            progress(Progress::Advanced { stage: stage() });
            progress(Progress::Judged {
                success: meta.success,
            });
            Ok::<(), RecordError>(())
        },
    );
    progress(Progress::Finished { stage: stage() });
    times.episodes_s = started.elapsed().as_secs_f64();
    add_stage_times(out, times)?;
    Ok(recorded?)
}

/// The assembly settings of a run (also used by `merge`).
pub fn assemble_config<'a>(task: &'a Task, config: &'a GenerateConfig) -> AssembleConfig<'a> {
    AssembleConfig {
        task: &task.spec.description,
        train: config.train,
        test: config.test,
        formats: &config.formats,
        run: serde_json::json!({
            "task": config.task,
            "method": config.method,
            "preset": config.preset,
            "states_asked": config.states,
            "max_states": config.max_states,
            "seed": config.seed,
            "shards": config.shard.1,
            "size": config.size,
            "cameras": config.cameras,
            "renderer": (config.cameras == Cameras::Both).then_some(config.renderer),
            "check": config.check,
        }),
        check: config.check.map(|spec| (spec, check_seed(task, config))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_run_is_topped_up_by_its_yield_within_the_limit() {
        // Filled, or at the limit: no more.
        assert_eq!(topped_up(10, 8, 8, 100), None);
        assert_eq!(topped_up(100, 3, 8, 100), None);
        // Half succeeded, 10 missing: 10 / 0.5 * 1.1 = 22 more.
        assert_eq!(topped_up(40, 20, 30, 1000), Some(62));
        // The limit caps it; none succeeded yet: twice as many.
        assert_eq!(topped_up(40, 20, 30, 50), Some(50));
        assert_eq!(topped_up(7, 0, 5, 1000), Some(14));
        // At least one more.
        assert_eq!(topped_up(1000, 999, 1000, 5000), Some(1002));
    }

    #[test]
    fn only_a_raised_limit_extends_a_run() {
        let run = GenerateConfig {
            task: "rope".into(),
            method: GenerateMethod::Dg,
            preset: Preset::Default,
            states: 30,
            train: 20,
            test: 0,
            seed: None,
            shard: (0, 1),
            formats: vec![Format::LerobotV3],
            size: None,
            cameras: Cameras::None,
            renderer: RendererKind::Flat,
            strategy: None,
            warp: None,
            max_states: None,
            check: None,
        };
        let raised = GenerateConfig {
            max_states: Some(90),
            ..run.clone()
        };
        assert!(raised.extends(&run));
        assert!(!run.extends(&raised), "a lower limit");
        let other = GenerateConfig {
            train: 21,
            ..raised.clone()
        };
        assert!(!other.extends(&run));
        assert_eq!(run.state_limit(), 30);
        assert_eq!(raised.state_limit(), 90);
    }
}
