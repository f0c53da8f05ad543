//! The host's side of the iceoryx2 services: the node every port hangs
//! from, the policy client, the Rust policy server, the plugin processes'
//! client and server, the particle stream and the control service.

pub mod control;
pub mod particle_stream;
pub mod plugin_client;
pub mod plugin_server;
pub mod policy_client;
pub mod policy_server;

use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::request_response::PortFactory;
use std::fmt::Debug;
use thiserror::Error;

use crate::error::BoxError;

/// Why the host could not join iceoryx2.
#[derive(Debug, Error)]
pub enum NodeError {
    /// The node name is not a valid iceoryx2 name.
    #[error("'{name}' is not a valid iceoryx2 node name")]
    Name {
        /// The name given.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: BoxError,
    },
    /// The node could not be created (shared memory unavailable or full).
    #[error(
        "could not create the iceoryx2 node '{name}' (are /dev/shm and iceoryx2's folder /tmp/iceoryx2 writable by this user?)"
    )]
    Create {
        /// The node's name.
        name: String,
        /// iceoryx2's reason.
        #[source]
        source: BoxError,
    },
}

/// A text that is not an iceoryx2 service name.
#[derive(Debug, Error)]
#[error("'{name}' is not a valid iceoryx2 service name")]
pub struct ServiceNameError {
    /// The text given.
    pub name: String,
    /// iceoryx2's reason.
    #[source]
    pub source: BoxError,
}

/// A node named `name` for this process's ports. iceoryx2 logs only errors,
/// and does not take over Ctrl-C.
pub fn node(name: &str) -> Result<Node<ipc::Service>, NodeError> {
    node_of::<ipc::Service>(name)
}

/// A node of iceoryx2's service flavour `S` named `name` (as [`node`]).
pub fn node_of<S: iceoryx2::service::Service>(name: &str) -> Result<Node<S>, NodeError> {
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(|e| NodeError::Name {
        name: name.into(),
        source: e.into(),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| NodeError::Create {
            name: name.into(),
            source: e.into(),
        })
}

/// Removes what processes that died left in shared memory, from `node`;
/// gives how many dead nodes were cleaned.
pub fn clean_dead_nodes(node: &Node<ipc::Service>) -> u64 {
    node.try_cleanup_dead_nodes().cleanups
}

/// A service name from text, or why it is not one.
pub fn parse_service_name(name: &str) -> Result<ServiceName, ServiceNameError> {
    ServiceName::new(name).map_err(|e| ServiceNameError {
        name: name.into(),
        source: e.into(),
    })
}

/// A request-response service whose requests are slices of `Req` under
/// header `ReqH` and whose responses are slices of `Resp` under `RespH`.
pub type SliceService<Req, ReqH, Resp, RespH> =
    PortFactory<ipc::Service, [Req], ReqH, [Resp], RespH>;

/// A server of a [`SliceService`].
pub type SliceServer<Req, ReqH, Resp, RespH> = Server<ipc::Service, [Req], ReqH, [Resp], RespH>;

/// A [`SliceService`] and a server on it.
pub type OpenedServer<Req, ReqH, Resp, RespH> = (
    SliceService<Req, ReqH, Resp, RespH>,
    SliceServer<Req, ReqH, Resp, RespH>,
);

/// Opens service `name` on `node` (creating it if no process has) and a
/// server on it whose first responses hold up to `initial_len` elements
/// (more are allocated in powers of two). Gives the step iceoryx2 refused
/// and its reason.
pub fn open_slice_server<Req, ReqH, Resp, RespH>(
    node: &Node<ipc::Service>,
    name: &ServiceName,
    initial_len: usize,
) -> Result<OpenedServer<Req, ReqH, Resp, RespH>, (&'static str, BoxError)>
where
    Req: Debug + ZeroCopySend + 'static,
    ReqH: Debug + ZeroCopySend + 'static,
    Resp: Debug + ZeroCopySend + 'static,
    RespH: Debug + ZeroCopySend + 'static,
{
    let port_factory = node
        .service_builder(name)
        .request_response::<[Req], [Resp]>()
        .request_user_header::<ReqH>()
        .response_user_header::<RespH>()
        .open_or_create()
        .map_err(|e| ("open or create the service", e.into()))?;
    let server = port_factory
        .server_builder()
        .initial_max_slice_len(initial_len)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| ("create its server", e.into()))?;
    Ok((port_factory, server))
}

/// How a server waits between polls that found no request: it yields for
/// the first 20,000 empty polls, then sleeps 200 us between them, until a
/// request comes.
#[derive(Debug, Default)]
pub struct Idle(u32);

impl Idle {
    /// Waits once after an empty poll.
    pub fn pause(&mut self) {
        self.0 = self.0.saturating_add(1);
        match self.0 < 20_000 {
            true => std::thread::yield_now(),
            false => std::thread::sleep(std::time::Duration::from_micros(200)),
        }
    }

    /// A request came: spin again.
    pub fn reset(&mut self) {
        self.0 = 0;
    }
}
