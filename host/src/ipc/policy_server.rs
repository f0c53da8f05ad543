//! The server side of `deformgen/<run>/policy` in Rust: answers each
//! request with what a policy function makes of its header and payload.
//! The Rust echo server and `deformgen policy serve` both run on it.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use deformgen_ipc_schemas::services::policy::{
    ACTION_DIM, PolicyRequestHeader, PolicyResponseHeader, PolicyStatus, RequestElement,
    ResponseElement,
};
use iceoryx2::prelude::*;

use crate::eval::policy::PolicyAnswer;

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
) -> Result<u64, String> {
    let node = super::node("deformgen-policy").map_err(|e| e.to_string())?;
    let name = super::parse_service_name(service)?;
    let port_factory = node
        .service_builder(&name)
        .request_response::<[RequestElement], [ResponseElement]>()
        .request_user_header::<PolicyRequestHeader>()
        .response_user_header::<PolicyResponseHeader>()
        .open_or_create()
        .map_err(|e| format!("policy service '{service}': {e:?}"))?;
    let server = port_factory
        .server_builder()
        .initial_max_slice_len(max_horizon * ACTION_DIM)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| format!("policy server on '{service}': {e:?}"))?;
    ready();
    let mut answered = 0;
    let mut idle = 0u32;
    while !stop.load(Ordering::Relaxed) {
        let Some(request) = server.receive().map_err(|e| format!("{e:?}"))? else {
            idle = idle.saturating_add(1);
            match idle < 20_000 {
                true => std::thread::yield_now(),
                false => std::thread::sleep(Duration::from_micros(200)),
            }
            continue;
        };
        idle = 0;
        let answer = act(request.user_header(), request.payload());
        let (status, actions, message) = match answer {
            Ok(PolicyAnswer::Actions(actions)) => (PolicyStatus::Actions, actions, String::new()),
            Ok(PolicyAnswer::Done) => (PolicyStatus::Done, Vec::new(), String::new()),
            Err(message) => (PolicyStatus::Error, Vec::new(), message),
        };
        let mut response = request
            .loan_slice_uninit(actions.len() * ACTION_DIM)
            .map_err(|e| format!("{e:?}"))?;
        *response.user_header_mut() =
            PolicyResponseHeader::new(status, actions.len(), ACTION_DIM, &message);
        let flat = actions.as_flattened();
        let response = response.write_from_fn(|i| flat[i]);
        response.send().map_err(|e| format!("{e:?}"))?;
        answered += 1;
    }
    Ok(answered)
}
