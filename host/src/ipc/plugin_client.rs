//! The host's client of a plugin process over `deformgen/<run>/plugin/<name>`:
//! the states and trajectory are written once into the loaned request, and
//! the answer is read from the response in place. The ports are of
//! iceoryx2's thread-safe flavour (the same shared memory as the plain
//! one), so the workers of a run share one connection.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use deformgen_ipc_schemas::plugin::abi::{PlanStep, PluginKind};
use deformgen_ipc_schemas::plugin::author::{PerturbInput, Perturbation, WarpInput};
use deformgen_ipc_schemas::services::plugin::{
    FRAME_FLOATS, PLAN_STEP_FLOATS, PluginElement, PluginRequestHeader, PluginResponseHeader,
    RequestKind, ResponseKind, ResponseStatus,
};
use iceoryx2::port::client::Client;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::PortFactory as _;
use iceoryx2::service::port_factory::request_response::PortFactory;
use thiserror::Error;

use super::plugin_server::Identity;
use crate::error::BoxError;

type Flavour = ipc_threadsafe::Service;
type PluginPort =
    Client<Flavour, [PluginElement], PluginRequestHeader, [PluginElement], PluginResponseHeader>;
type PluginService = PortFactory<
    Flavour,
    [PluginElement],
    PluginRequestHeader,
    [PluginElement],
    PluginResponseHeader,
>;

/// How long to spin before sleeping between polls for the answer.
const SPIN: Duration = Duration::from_millis(2);
/// How often a call waiting for its answer checks that the process lives.
const DEATH_CHECK: Duration = Duration::from_millis(100);

/// The service name of plugin process `name` of run `run`.
pub fn plugin_service(run: &str, name: &str) -> String {
    deformgen_ipc_schemas::services::service_name(run, &format!("plugin/{name}"))
}

/// Why a plugin process could not be reached.
#[derive(Debug, Error)]
pub enum ConnectError {
    /// No process serves the name.
    #[error(
        "no plugin process serves '{service}' (start one with `deformgen plugin-host LIBRARY --as NAME --run RUN` or the Python package's PerturbServer/WarpServer, under the same run)"
    )]
    Missing {
        /// The service name.
        service: String,
    },
    /// The service carries other payload types than this host's.
    #[error(
        "plugin service '{service}' carries other payload types than this host ({detail}); rebuild or update the plugin process against this deformgen's schemas (`deformgen schemas` prints them)"
    )]
    Incompatible {
        /// The service name.
        service: String,
        /// What differs.
        detail: String,
    },
    /// iceoryx2 refused a step of connecting.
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

/// Why one call to a plugin process gave no usable answer.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum CallFailure {
    /// The process is gone (died or stopped serving) or the transport failed.
    #[error("{0}")]
    Gone(String),
    /// No answer came in time.
    #[error(
        "no answer within {0} ms (the plugin process hangs or is too slow; see --plugin-timeout-ms)"
    )]
    Timeout(u64),
    /// The answer is not what the request allows.
    #[error("{0}")]
    Malformed(String),
    /// The plugin reported an error.
    #[error("{0}")]
    Failed(String),
    /// The plugin panicked or raised.
    #[error("{0}")]
    Panicked(String),
}

/// Who answered a call.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Described {
    /// The plugin's kind, name and version.
    pub identity: Identity,
    /// The serving process's instance (new for every process under the name).
    pub instance: u64,
}

/// A connection to one plugin process's service.
pub struct PluginConnection {
    node: Node<Flavour>,
    service: String,
    port_factory: PluginService,
    client: Mutex<(PluginPort, u64)>,
    timeout: Duration,
}

impl PluginConnection {
    /// Opens `service`, whose calls may take at most `timeout` each. A
    /// missing service, one without a server, and one of other payload
    /// types are refused here.
    pub fn connect(service: &str, timeout: Duration) -> Result<Self, ConnectError> {
        let failed = |step: &'static str, source: BoxError| ConnectError::Service {
            service: service.into(),
            step,
            source,
        };
        let node = super::node_of::<Flavour>("deformgen-plugin-client")
            .map_err(|e| failed("join iceoryx2", e.into()))?;
        let name =
            super::parse_service_name(service).map_err(|e| failed("parse the name", e.into()))?;
        let port_factory = match node
            .service_builder(&name)
            .request_response::<[PluginElement], [PluginElement]>()
            .request_user_header::<PluginRequestHeader>()
            .response_user_header::<PluginResponseHeader>()
            .open()
        {
            Ok(f) => f,
            Err(RequestResponseOpenError::DoesNotExist) => {
                return Err(ConnectError::Missing {
                    service: service.into(),
                });
            }
            Err(RequestResponseOpenError::IncompatibleRequestOrResponseType) => {
                return Err(ConnectError::Incompatible {
                    service: service.into(),
                    detail: "the request or response type names, sizes or alignments differ".into(),
                });
            }
            Err(e) => return Err(failed("open the service", e.into())),
        };
        let client = port_factory
            .client_builder()
            .initial_max_slice_len(1024)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| failed("create a client", e.into()))?;
        let connection = Self {
            node,
            service: service.into(),
            port_factory,
            client: Mutex::new((client, 0)),
            timeout,
        };
        if !connection.has_server() {
            return Err(ConnectError::Missing {
                service: service.into(),
            });
        }
        Ok(connection)
    }

    /// The service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Whether a live process serves the name (dead ones are cleaned first).
    fn has_server(&self) -> bool {
        if self.port_factory.dynamic_config().number_of_servers() > 0 {
            return true;
        }
        self.node.try_cleanup_dead_nodes();
        self.port_factory.dynamic_config().number_of_servers() > 0
    }

    /// Asks the serving process who it is.
    pub fn describe(&self) -> Result<Described, CallFailure> {
        let header = PluginRequestHeader {
            kind: RequestKind::Describe as u32,
            ..Default::default()
        };
        self.call(
            header,
            "",
            |_| {},
            |response, _| {
                expect_kind(response, &[ResponseKind::Description])?;
                Ok(())
            },
        )
        .map(|(described, ())| described)
    }

    /// Asks a perturbation process for one state; `out` receives edited positions.
    pub fn perturb(
        &self,
        call: &PerturbInput<'_>,
        out: &mut [[f32; 3]],
    ) -> Result<(Described, Perturbation), CallFailure> {
        let n = call.positions.len();
        let header = PluginRequestHeader {
            kind: RequestKind::Perturb as u32,
            params_len: call.params.len() as u32,
            index: call.index,
            seed: call.seed,
            particles: n as u64,
            grasp: call.grasp,
            table_height: call.table_height,
            ..Default::default()
        };
        let write = |payload: &mut [f32]| {
            payload[..3 * n].copy_from_slice(call.positions.as_flattened());
            payload[3 * n..6 * n].copy_from_slice(call.rest.as_flattened());
        };
        self.call(
            header,
            call.params,
            write,
            |response, payload| match expect_kind(
                response,
                &[ResponseKind::Edited, ResponseKind::Plan],
            )? {
                ResponseKind::Edited => {
                    if response.count as usize != n {
                        return Err(format!(
                            "it edited {} particles; the state has {n}",
                            response.count
                        ));
                    }
                    out.as_flattened_mut().copy_from_slice(payload);
                    Ok(Perturbation::Edited)
                }
                _ => Ok(Perturbation::Plan(
                    payload
                        .chunks_exact(PLAN_STEP_FLOATS)
                        .map(|s| PlanStep {
                            translation: [s[0], s[1], s[2]],
                            yaw: s[3],
                            gripper: s[4],
                        })
                        .collect(),
                )),
            },
        )
    }

    /// Asks a warp process to transfer `input.trajectory` into `out`.
    pub fn warp(
        &self,
        input: &WarpInput<'_>,
        out: &mut [[f32; 8]],
    ) -> Result<Described, CallFailure> {
        let n = input.source.len();
        let frames = input.trajectory.len();
        let header = PluginRequestHeader {
            kind: RequestKind::Warp as u32,
            params_len: input.params.len() as u32,
            particles: n as u64,
            frames: frames as u64,
            ..Default::default()
        };
        let write = |payload: &mut [f32]| {
            payload[..3 * n].copy_from_slice(input.source.as_flattened());
            payload[3 * n..6 * n].copy_from_slice(input.target.as_flattened());
            payload[6 * n..6 * n + FRAME_FLOATS * frames]
                .copy_from_slice(input.trajectory.as_flattened());
        };
        self.call(header, input.params, write, |response, payload| {
            expect_kind(response, &[ResponseKind::Warped])?;
            if response.count as usize != frames {
                return Err(format!(
                    "it warped {} frames; the trajectory has {frames}",
                    response.count
                ));
            }
            if let Some(i) = payload.iter().position(|v| !v.is_finite()) {
                return Err(format!(
                    "frame {} of its trajectory holds a non-finite value",
                    i / FRAME_FLOATS
                ));
            }
            out.as_flattened_mut().copy_from_slice(payload);
            Ok(())
        })
        .map(|(described, ())| described)
    }

    /// Sends one request (`header`, its data written by `write`, then
    /// `params`) and reads the first answer with `read`.
    fn call<T>(
        &self,
        mut header: PluginRequestHeader,
        params: &str,
        write: impl FnOnce(&mut [f32]),
        read: impl FnOnce(&PluginResponseHeader, &[f32]) -> Result<T, String>,
    ) -> Result<(Described, T), CallFailure> {
        let transport = |step: &str, e: BoxError| {
            CallFailure::Gone(format!(
                "'{}': {step}: {}",
                self.service,
                crate::error::chain(&*e)
            ))
        };
        let mut guard = self
            .client
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let (client, jobs) = &mut *guard;
        *jobs += 1;
        header.job = *jobs;
        let mut request = client
            .loan_slice(header.payload_floats())
            .map_err(|e| transport("loaning the request", e.into()))?;
        *request.user_header_mut() = header;
        write(request.payload_mut());
        header.write_params(request.payload_mut(), params);
        let started = Instant::now();
        let pending = request
            .send()
            .map_err(|e| transport("sending the request", e.into()))?;
        let mut next_check = DEATH_CHECK;
        loop {
            // The connection state first: an answer sent before a
            // disconnect is still received below.
            let connected = pending.is_connected();
            if let Some(response) = pending
                .receive()
                .map_err(|e| transport("receiving the answer", e.into()))?
            {
                return read_answer(response.user_header(), response.payload(), read);
            }
            if !connected {
                return Err(CallFailure::Gone(format!(
                    "the process serving '{}' disconnected before answering (it stopped or died)",
                    self.service
                )));
            }
            let waited = started.elapsed();
            // A process killed outright leaves its server registered until
            // its node is cleaned: look for that every DEATH_CHECK.
            if waited >= next_check {
                next_check += DEATH_CHECK;
                self.node.try_cleanup_dead_nodes();
                if self.port_factory.dynamic_config().number_of_servers() == 0 {
                    return Err(CallFailure::Gone(format!(
                        "the process serving '{}' died (no server is left on the service)",
                        self.service
                    )));
                }
            }
            if waited > self.timeout {
                return Err(CallFailure::Timeout(self.timeout.as_millis() as u64));
            }
            if waited < SPIN {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(50));
            }
        }
    }
}

/// The response's kind if it is one of `allowed`, or what is wrong.
fn expect_kind(
    response: &PluginResponseHeader,
    allowed: &[ResponseKind],
) -> Result<ResponseKind, String> {
    match ResponseKind::from_code(response.kind) {
        Some(kind) if allowed.contains(&kind) => Ok(kind),
        Some(kind) => Err(format!(
            "it answered with a response of the wrong kind ({kind:?}, where {allowed:?} was asked)"
        )),
        None => Err(format!("unknown response kind code {}", response.kind)),
    }
}

/// Checks a response's status and size, then reads it with `read`.
fn read_answer<T>(
    response: &PluginResponseHeader,
    payload: &[f32],
    read: impl FnOnce(&PluginResponseHeader, &[f32]) -> Result<T, String>,
) -> Result<(Described, T), CallFailure> {
    let kind = PluginKind::from_code(response.plugin_kind).ok_or_else(|| {
        CallFailure::Malformed(format!("unknown plugin kind code {}", response.plugin_kind))
    })?;
    let described = Described {
        identity: Identity {
            kind,
            name: response.name(),
            version: response.version(),
        },
        instance: response.instance,
    };
    match ResponseStatus::from_code(response.status) {
        Some(ResponseStatus::Ok) => {}
        Some(ResponseStatus::Error) => return Err(CallFailure::Failed(response.message())),
        Some(ResponseStatus::Panic) => return Err(CallFailure::Panicked(response.message())),
        None => {
            return Err(CallFailure::Malformed(format!(
                "unknown status code {}",
                response.status
            )));
        }
    }
    if payload.len() != response.payload_floats() {
        return Err(CallFailure::Malformed(format!(
            "its payload holds {} floats; its header says {}",
            payload.len(),
            response.payload_floats()
        )));
    }
    read(response, payload)
        .map(|value| (described, value))
        .map_err(CallFailure::Malformed)
}
