//! The server side of `deformgen/<run>/plugin/<name>` in Rust: answers
//! each call with what a plugin function makes of it, reading the host's
//! states in place. `deformgen plugin-host` runs a library on it.
//!
//! Taking a name over: the server starts, then sends a retire request on
//! its own service; a server of another instance answers it and stops, so
//! the newest process serves the name's next call.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime};

use deformgen_ipc_schemas::plugin::abi::{PlanStep, PluginKind};
use deformgen_ipc_schemas::plugin::author::{PerturbInput, WarpInput};
use deformgen_ipc_schemas::services::plugin::{
    FRAME_FLOATS, PluginElement, PluginRequestHeader, PluginResponseHeader, RequestKind,
    ResponseKind, ResponseStatus,
};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::prelude::*;
use thiserror::Error;

use crate::error::BoxError;

/// How long a new server waits for the one it replaces to retire.
const RETIRE_WAIT: Duration = Duration::from_secs(5);

/// Why a plugin server stopped serving.
#[derive(Debug, Error)]
pub enum PluginServeError {
    /// iceoryx2 could not be joined.
    #[error(transparent)]
    Node(#[from] super::NodeError),
    /// The service name is not one iceoryx2 takes.
    #[error(transparent)]
    Name(#[from] super::ServiceNameError),
    /// iceoryx2 refused a step of serving.
    #[error("plugin service '{service}': could not {step}")]
    Service {
        /// The service name.
        service: String,
        /// What was being done.
        step: &'static str,
        /// iceoryx2's reason.
        #[source]
        source: BoxError,
    },
}

/// Who serves: the plugin's kind, name and version.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Identity {
    /// The plugin's kind.
    pub kind: PluginKind,
    /// Its name.
    pub name: String,
    /// Its version.
    pub version: String,
}

/// One call, its arrays borrowed from the request's shared memory.
pub enum PluginCall<'a> {
    /// A perturbation: `out` of [`PluginAnswer::Edited`] starts as the positions.
    Perturb(PerturbInput<'a>),
    /// A warp.
    Warp(WarpInput<'a>),
}

/// What a call gave.
pub enum PluginAnswer {
    /// The edited positions.
    Edited(Vec<[f32; 3]>),
    /// Gripper steps to execute.
    Plan(Vec<PlanStep>),
    /// The warped trajectory.
    Warped(Vec<[f32; 8]>),
}

/// Why a call gave nothing.
pub enum PluginRefusal {
    /// The plugin failed, with its message.
    Failed(String),
    /// The plugin panicked, with its message.
    Panicked(String),
}

/// Why the server returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// `stop` was set.
    Stopped,
    /// A newer process took the name.
    Retired,
}

/// Serves `service` as `identity` until `stop` is set or a newer process
/// takes the name: each call gets what `answer` makes of it. `ready` is
/// called once this server is the one serving. Gives why it ended and the
/// number of calls answered.
pub fn serve_plugin(
    service: &str,
    identity: &Identity,
    stop: &AtomicBool,
    ready: impl FnOnce(),
    mut answer: impl FnMut(PluginCall<'_>) -> Result<PluginAnswer, PluginRefusal>,
) -> Result<(Ended, u64), PluginServeError> {
    let failed = |step: &'static str, source: BoxError| PluginServeError::Service {
        service: service.into(),
        step,
        source,
    };
    let node = super::node("deformgen-plugin")?;
    let name = super::parse_service_name(service)?;
    let (port_factory, server) = super::open_slice_server::<
        PluginElement,
        PluginRequestHeader,
        PluginElement,
        PluginResponseHeader,
    >(&node, &name, 1024)
    .map_err(|(step, source)| failed(step, source))?;
    let instance = instance_id();
    let label = (
        identity.kind.code(),
        identity.name.as_str(),
        identity.version.as_str(),
        instance,
    );
    // Retire whoever served the name before: they answer and stop.
    let retire_client = port_factory
        .client_builder()
        .create()
        .map_err(|e| failed("create the retiring client", e.into()))?;
    let mut retiring = None;
    if port_factory.dynamic_config().number_of_servers() > 1 {
        let mut request = retire_client
            .loan_slice(0)
            .map_err(|e| failed("loan the retire request", e.into()))?;
        *request.user_header_mut() = PluginRequestHeader {
            kind: RequestKind::Retire as u32,
            job: instance,
            ..Default::default()
        };
        retiring = Some((
            request
                .send()
                .map_err(|e| failed("send the retire request", e.into()))?,
            Instant::now(),
        ));
    }
    let mut ready = Some(ready);
    let mut answered = 0;
    let mut idle = super::Idle::default();
    while !stop.load(Ordering::Relaxed) {
        if let Some((pending, since)) = &retiring {
            // Retired: it answered, or it left before its answer was read.
            let left = !pending.is_connected();
            let retired = pending
                .receive()
                .map_err(|e| failed("receive the retire answer", e.into()))?
                .is_some();
            if retired || left || since.elapsed() > RETIRE_WAIT {
                retiring = None;
            }
        }
        if retiring.is_none()
            && let Some(ready) = ready.take()
        {
            ready();
        }
        let Some(request) = server
            .receive()
            .map_err(|e| failed("receive a request", e.into()))?
        else {
            idle.pause();
            continue;
        };
        idle.reset();
        let header = *request.user_header();
        match RequestKind::from_code(header.kind) {
            Some(RequestKind::Retire) if header.job == instance => continue,
            Some(RequestKind::Retire) => {
                respond(
                    &request,
                    label,
                    ResponseStatus::Ok,
                    ResponseKind::Retired,
                    &[],
                    "",
                )
                .map_err(|e| failed("answer the retire request", e))?;
                return Ok((Ended::Retired, answered));
            }
            Some(RequestKind::Describe) => {
                respond(
                    &request,
                    label,
                    ResponseStatus::Ok,
                    ResponseKind::Description,
                    &[],
                    "",
                )
                .map_err(|e| failed("answer a description request", e))?;
                continue;
            }
            _ => {}
        }
        let outcome = header
            .read_params(request.payload())
            .map_err(PluginRefusal::Failed)
            .and_then(|params| {
                let call =
                    call(&header, request.payload(), &params).map_err(PluginRefusal::Failed)?;
                answer(call)
            });
        let (status, kind, floats, message) = match outcome {
            Ok(PluginAnswer::Edited(p)) => (
                ResponseStatus::Ok,
                ResponseKind::Edited,
                p.concat(),
                String::new(),
            ),
            Ok(PluginAnswer::Plan(steps)) => {
                let floats = steps
                    .iter()
                    .flat_map(|s| {
                        [
                            s.translation[0],
                            s.translation[1],
                            s.translation[2],
                            s.yaw,
                            s.gripper,
                        ]
                    })
                    .collect();
                (
                    ResponseStatus::Ok,
                    ResponseKind::Plan,
                    floats,
                    String::new(),
                )
            }
            Ok(PluginAnswer::Warped(t)) => (
                ResponseStatus::Ok,
                ResponseKind::Warped,
                t.concat(),
                String::new(),
            ),
            Err(PluginRefusal::Failed(m)) => (
                ResponseStatus::Error,
                ResponseKind::Description,
                Vec::new(),
                m,
            ),
            Err(PluginRefusal::Panicked(m)) => (
                ResponseStatus::Panic,
                ResponseKind::Description,
                Vec::new(),
                m,
            ),
        };
        respond(&request, label, status, kind, &floats, &message)
            .map_err(|e| failed("send a response", e))?;
        answered += 1;
    }
    Ok((Ended::Stopped, answered))
}

type Request = ActiveRequest<
    ipc::Service,
    [PluginElement],
    PluginRequestHeader,
    [PluginElement],
    PluginResponseHeader,
>;

/// Sends one response of `kind` holding `floats`.
fn respond(
    request: &Request,
    label: (u32, &str, &str, u64),
    status: ResponseStatus,
    kind: ResponseKind,
    floats: &[f32],
    message: &str,
) -> Result<(), BoxError> {
    let count = floats.len().checked_div(kind.entry_floats()).unwrap_or(0);
    let mut response = request.loan_slice_uninit(floats.len())?;
    *response.user_header_mut() = PluginResponseHeader::new(label, status, (kind, count), message);
    response.write_from_fn(|i| floats[i]).send()?;
    Ok(())
}

/// The call a request holds, its arrays viewed in place, or why it holds none.
fn call<'a>(
    header: &PluginRequestHeader,
    payload: &'a [f32],
    params: &'a str,
) -> Result<PluginCall<'a>, String> {
    if payload.len() != header.payload_floats() {
        return Err(format!(
            "the request's payload holds {} floats; its header says {}",
            payload.len(),
            header.payload_floats()
        ));
    }
    let n = header.particles as usize;
    let states = |k: usize| payload[3 * n * k..3 * n * (k + 1)].as_chunks::<3>().0;
    match RequestKind::from_code(header.kind) {
        Some(RequestKind::Perturb) => Ok(PluginCall::Perturb(PerturbInput {
            positions: states(0),
            rest: states(1),
            params,
            seed: header.seed,
            index: header.index,
            grasp: header.grasp,
            table_height: header.table_height,
        })),
        Some(RequestKind::Warp) => Ok(PluginCall::Warp(WarpInput {
            source: states(0),
            target: states(1),
            trajectory: payload[6 * n..6 * n + FRAME_FLOATS * header.frames as usize]
                .as_chunks::<8>()
                .0,
            params,
        })),
        _ => Err(format!("unknown request kind code {}", header.kind)),
    }
}

/// A number no other process serving now will have: the process id and the start time.
fn instance_id() -> u64 {
    let nanos = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    nanos ^ (u64::from(std::process::id()) << 40)
}
