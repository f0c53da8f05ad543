//! The host's side of the iceoryx2 services: the node every port hangs
//! from, the policy client, the Rust policy server, the particle stream and
//! the control service.

pub mod control;
pub mod particle_stream;
pub mod policy_client;
pub mod policy_server;

use iceoryx2::prelude::*;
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
    set_log_level_from_env_or(LogLevel::Error);
    let node_name = NodeName::new(name).map_err(|e| NodeError::Name {
        name: name.into(),
        source: e.into(),
    })?;
    NodeBuilder::new()
        .name(&node_name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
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
