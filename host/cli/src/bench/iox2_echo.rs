//! A policy server in Rust that answers every observation with its own
//! state repeated: the reference peer for round-trip benchmarks and tests.

use std::sync::atomic::AtomicBool;

use crate::ipc::policy_server::{PolicyServeError, serve_policy};
use crate::policy::PolicyAnswer;

/// Serves `service` until `stop` is set: each request gets `horizon`
/// copies of its state. `ready` is called once the server is listening.
/// Gives the number of requests answered.
pub fn serve_echo(
    service: &str,
    horizon: usize,
    stop: &AtomicBool,
    ready: impl FnOnce(),
) -> Result<u64, PolicyServeError> {
    serve_policy(service, horizon, stop, ready, |header, _| {
        Ok(PolicyAnswer::Actions(vec![header.state; horizon]))
    })
}
