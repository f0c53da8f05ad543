//! The server side of `deformgen/<run>/policy` in Rust: answers each
//! request with what a policy function makes of its header and payload.
//! The Rust echo server and `deformgen policy serve` both run on it.

use std::sync::atomic::{AtomicBool, Ordering};

use deformgen_ipc_schemas::services::policy::{
    ACTION_DIM, PolicyRequestHeader, PolicyResponseHeader, PolicyStatus, RequestElement,
    ResponseElement,
};
use thiserror::Error;

use crate::error::BoxError;
use crate::policy::PolicyAnswer;

/// Why a policy server stopped serving.
#[derive(Debug, Error)]
pub enum PolicyServeError {
    /// iceoryx2 could not be joined.
    #[error(transparent)]
    Node(#[from] super::NodeError),
    /// The service name is not one iceoryx2 takes.
    #[error(transparent)]
    Name(#[from] super::ServiceNameError),
    /// iceoryx2 refused a step of serving.
    #[error("policy service '{service}': could not {step}")]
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

/// Serves `service` until `stop` is set: each request gets what `act`
/// answers for its header and payload (at most `max_horizon` actions; an
/// error is sent as the error status with its message). `ready` is called
/// once the server is listening. Gives the number of requests answered.
pub fn serve_policy(
    service: &str,
    max_horizon: usize,
    stop: &AtomicBool,
    ready: impl FnOnce(),
    mut act: impl FnMut(&PolicyRequestHeader, &[u8]) -> Result<PolicyAnswer, String>,
) -> Result<u64, PolicyServeError> {
    let failed = |step: &'static str, source: BoxError| PolicyServeError::Service {
        service: service.into(),
        step,
        source,
    };
    let node = super::node("deformgen-policy")?;
    let name = super::parse_service_name(service)?;
    let (_service, server) = super::open_slice_server::<
        RequestElement,
        PolicyRequestHeader,
        ResponseElement,
        PolicyResponseHeader,
    >(&node, &name, max_horizon * ACTION_DIM)
    .map_err(|(step, source)| failed(step, source))?;
    ready();
    let mut answered = 0;
    let mut idle = super::Idle::default();
    while !stop.load(Ordering::Relaxed) {
        let Some(request) = server
            .receive()
            .map_err(|e| failed("receive a request", e.into()))?
        else {
            idle.pause();
            continue;
        };
        idle.reset();
        let answer = act(request.user_header(), request.payload());
        let (status, actions, message) = match answer {
            Ok(PolicyAnswer::Actions(actions)) => (PolicyStatus::Actions, actions, String::new()),
            Ok(PolicyAnswer::Done) => (PolicyStatus::Done, Vec::new(), String::new()),
            Err(message) => (PolicyStatus::Error, Vec::new(), message),
        };
        let mut response = request
            .loan_slice_uninit(actions.len() * ACTION_DIM)
            .map_err(|e| failed("loan a response", e.into()))?;
        *response.user_header_mut() =
            PolicyResponseHeader::new(status, actions.len(), ACTION_DIM, &message);
        let flat = actions.as_flattened();
        let response = response.write_from_fn(|i| flat[i]);
        response
            .send()
            .map_err(|e| failed("send a response", e.into()))?;
        answered += 1;
    }
    Ok(answered)
}
