//! A policy server in Rust that answers every observation with its own
//! state repeated: the reference peer for round-trip benchmarks and tests.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use deformgen_ipc_schemas::services::policy::{
    ACTION_DIM, PolicyRequestHeader, PolicyResponseHeader, PolicyStatus, RequestElement,
    ResponseElement,
};
use iceoryx2::prelude::*;

/// Serves `service` until `stop` is set: each request gets `horizon`
/// copies of its state. `ready` is called once the server is listening.
/// Gives the number of requests answered.
pub fn serve_echo(
    service: &str,
    horizon: usize,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<u64, String> {
    let node = super::node("deformgen-echo").map_err(|e| e.to_string())?;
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
        .initial_max_slice_len(horizon * ACTION_DIM)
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
        let state = request.user_header().state;
        let mut response = request
            .loan_slice_uninit(horizon * ACTION_DIM)
            .map_err(|e| format!("{e:?}"))?;
        *response.user_header_mut() =
            PolicyResponseHeader::new(PolicyStatus::Actions, horizon, ACTION_DIM, "");
        let response = response.write_from_fn(|i| state[i % ACTION_DIM]);
        response.send().map_err(|e| format!("{e:?}"))?;
        answered += 1;
    }
    Ok(answered)
}
