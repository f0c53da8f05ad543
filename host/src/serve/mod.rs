//! `deformgen serve`: a long-running host. It answers the control service
//! (status, plugins list/load/swap, run a job, shut down) and publishes the
//! particle stream of its jobs, which run one at a time on a job thread.

pub mod jobs;
pub mod jobs_root;
pub mod registry;

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::Duration;

use deformgen_ipc_schemas::services::control::{
    ControlReply, ControlRequest, Job, JobEntry, JobState,
};
use deformgen_ipc_schemas::services::service_name;
use thiserror::Error;

use crate::error::chain;
use crate::ipc::control::ControlServer;
use crate::ipc::particle_stream::ParticleStream;
use jobs::{JobContext, run_job};
use jobs_root::JobsRoot;
use registry::PluginRegistry;

/// How long the host sleeps when no request is waiting.
const IDLE: Duration = Duration::from_millis(1);

/// What to serve.
pub struct ServeConfig {
    /// The task's name (for status and service names).
    pub task: String,
    /// The run name in the service names.
    pub run: String,
    /// What jobs need.
    pub context: JobContext,
    /// Particles of the task's object.
    pub particles: usize,
    /// The folder plugin names resolve in.
    pub plugins_dir: PathBuf,
    /// Plugins to load at start (names or paths).
    pub preload: Vec<String>,
    /// The folder jobs may write under.
    pub jobs_root: JobsRoot,
}

/// Why the host could not serve.
#[derive(Debug, Error)]
pub enum ServeError {
    /// iceoryx2 could not be joined.
    #[error(transparent)]
    Node(#[from] crate::ipc::NodeError),
    /// The control service could not be offered.
    #[error(transparent)]
    Control(#[from] crate::ipc::control::ControlError),
    /// The particle stream could not be offered.
    #[error(transparent)]
    Stream(#[from] crate::ipc::particle_stream::StreamError),
    /// A plugin given at start did not load.
    #[error("--load {library}")]
    Preload {
        /// The library.
        library: String,
        /// Why.
        #[source]
        source: registry::RegistryError,
    },
    /// The job thread ended before its particle stream was up.
    #[error("the job thread stopped before it offered the particle stream")]
    JobThread,
}

/// What the control loop answers with of the host's settings.
struct Host {
    task: String,
    run: String,
    jobs_root: JobsRoot,
}

/// What the control loop and the job thread share.
struct Shared {
    registry: PluginRegistry,
    jobs: Vec<JobEntry>,
}

/// Serves until a shutdown request; `ready` is called with the control
/// service's name once both services are up.
pub fn serve(config: ServeConfig, ready: impl FnOnce(&str)) -> Result<(), ServeError> {
    let node = crate::ipc::node("deformgen-serve")?;
    crate::ipc::clean_dead_nodes(&node);
    let control_name = service_name(&config.run, "control");
    let particles_name = service_name(&config.run, "particles");
    let control = ControlServer::create(&node, &control_name)?;
    let mut registry = PluginRegistry::new(config.plugins_dir.clone(), &config.run);
    for library in &config.preload {
        registry
            .load(library, None)
            .map_err(|source| ServeError::Preload {
                library: library.clone(),
                source,
            })?;
    }
    let shared = Arc::new(Mutex::new(Shared {
        registry,
        jobs: Vec::new(),
    }));
    let (jobs_in, jobs_out) = mpsc::channel::<(u64, Job)>();
    let (stream_up, stream_ready) = mpsc::channel::<Result<(), ServeError>>();
    let worker = {
        let shared = shared.clone();
        let context = config.context;
        let particles = config.particles;
        std::thread::spawn(move || {
            let stream = crate::ipc::node("deformgen-serve-jobs")
                .map_err(ServeError::from)
                .and_then(|n| Ok((ParticleStream::create(&n, &particles_name, particles)?, n)));
            let (stream, _node) = match stream {
                Ok(s) => {
                    let _ = stream_up.send(Ok(()));
                    s
                }
                Err(e) => {
                    let _ = stream_up.send(Err(e));
                    return;
                }
            };
            for (id, job) in jobs_out {
                let plugin = match &job {
                    Job::Perturb { plugin, .. } => lock(&shared).registry.get(plugin).ok(),
                    Job::Replay { .. } => None,
                };
                let state = match run_job(&context, id, &job, plugin, &stream) {
                    Ok(summary) => JobState::Done { summary },
                    Err(error) => JobState::Failed { error },
                };
                if let Some(entry) = lock(&shared).jobs.iter_mut().find(|j| j.id == id) {
                    entry.state = state;
                }
            }
        })
    };
    stream_ready.recv().unwrap_or(Err(ServeError::JobThread))?;
    ready(&control_name);
    let host = Host {
        task: config.task,
        run: config.run,
        jobs_root: config.jobs_root,
    };
    let mut shutting_down = false;
    while !shutting_down {
        let answered = control.answer_waiting(|request| {
            let reply = answer(&host, &shared, &jobs_in, request);
            shutting_down |= reply == ControlReply::ShuttingDown;
            reply
        })?;
        if answered == 0 {
            std::thread::sleep(IDLE);
        }
    }
    drop(jobs_in);
    let _ = worker.join();
    Ok(())
}

fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    shared.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The reply to one control request.
fn answer(
    host: &Host,
    shared: &Mutex<Shared>,
    jobs: &mpsc::Sender<(u64, Job)>,
    request: ControlRequest,
) -> ControlReply {
    let mut shared = lock(shared);
    let error = |e: &(dyn std::error::Error + 'static)| ControlReply::Error { message: chain(e) };
    match request {
        ControlRequest::Status => ControlReply::Status {
            task: host.task.clone(),
            run: host.run.clone(),
            plugins: shared.registry.list(),
            jobs: shared.jobs.clone(),
        },
        ControlRequest::ListPlugins => ControlReply::Plugins {
            plugins: shared.registry.list(),
        },
        ControlRequest::Load { library, name } => {
            match shared.registry.load(&library, name.as_deref()) {
                Ok(plugin) => ControlReply::Loaded {
                    plugin,
                    replaced: None,
                },
                Err(e) => error(&e),
            }
        }
        ControlRequest::Swap { name, library } => match shared.registry.swap(&name, &library) {
            Ok((plugin, replaced)) => ControlReply::Loaded {
                plugin,
                replaced: Some(replaced),
            },
            Err(e) => error(&e),
        },
        ControlRequest::Run(mut job) => {
            if let Job::Perturb { plugin, out, .. } = &mut job {
                if let Err(e) = shared.registry.get(plugin) {
                    return error(&e);
                }
                // The job writes to the path the check resolved, not to
                // the text it was given.
                match host.jobs_root.check(Path::new(out)) {
                    Ok(resolved) => *out = resolved.display().to_string(),
                    Err(e) => return error(&e),
                }
            }
            let id = shared.jobs.len() as u64 + 1;
            shared.jobs.push(JobEntry {
                id,
                job: job.clone(),
                state: JobState::Running,
            });
            match jobs.send((id, job)) {
                Ok(()) => ControlReply::Started { id },
                Err(_) => ControlReply::Error {
                    message: "the job thread has stopped".into(),
                },
            }
        }
        ControlRequest::Shutdown => ControlReply::ShuttingDown,
    }
}
