//! Both ends of `deformgen/<run>/control`: the running host answers JSON
//! requests; `deformgen plugins` and `deformgen job` send them.

use std::time::{Duration, Instant};

use deformgen_ipc_schemas::services::control::{ControlReply, ControlRequest, MAX_REQUEST_BYTES};
use iceoryx2::port::server::Server;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use thiserror::Error;

use crate::error::BoxError;

/// Bytes a reply may start with; larger ones grow the server's memory.
const INITIAL_REPLY_BYTES: usize = 64 * 1024;

/// Why a control request failed, or the control service could not be offered.
#[derive(Debug, Error)]
pub enum ControlError {
    /// No host offers the service.
    #[error("no deformgen host serves '{service}': start one with `deformgen serve --run {run}`")]
    NoHost {
        /// The service name.
        service: String,
        /// The run name.
        run: String,
    },
    /// The service name is not one iceoryx2 takes.
    #[error(transparent)]
    Name(#[from] super::ServiceNameError),
    /// iceoryx2 could not be joined to reach the service.
    #[error("control service '{service}'")]
    Node {
        /// The service name.
        service: String,
        /// Why.
        #[source]
        source: super::NodeError,
    },
    /// iceoryx2 refused a step of the exchange.
    #[error("control service '{service}': could not {step}")]
    Service {
        /// The service name.
        service: String,
        /// What was being done.
        step: &'static str,
        /// iceoryx2's reason.
        #[source]
        source: BoxError,
    },
    /// The request is larger than the service takes.
    #[error("the request is {bytes} bytes; at most {MAX_REQUEST_BYTES}")]
    TooLarge {
        /// Its size.
        bytes: usize,
    },
    /// The host did not answer in time.
    #[error("the host did not answer within {0:?}")]
    Timeout(Duration),
    /// The reply is not a control reply.
    #[error("the host's reply is not a control reply")]
    BadReply(#[source] serde_json::Error),
}

type ControlServerPort = Server<ipc::Service, [u8], (), [u8], ()>;

/// The host's end.
pub struct ControlServer {
    service: String,
    server: ControlServerPort,
}

impl ControlServer {
    /// Offers `service` from `node`.
    pub fn create(node: &Node<ipc::Service>, service: &str) -> Result<Self, ControlError> {
        let failed = |step: &'static str, source: BoxError| ControlError::Service {
            service: service.into(),
            step,
            source,
        };
        let name = super::parse_service_name(service)?;
        let server = node
            .service_builder(&name)
            .request_response::<[u8], [u8]>()
            .open_or_create()
            .map_err(|e| failed("open or create the service", e.into()))?
            .server_builder()
            .initial_max_slice_len(INITIAL_REPLY_BYTES)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| failed("offer it (is another host serving this run?)", e.into()))?;
        Ok(Self {
            service: service.into(),
            server,
        })
    }

    /// Answers every waiting request with `answer`; gives how many. A
    /// request that is not JSON of a [`ControlRequest`] gets an error reply.
    pub fn answer_waiting(
        &self,
        mut answer: impl FnMut(ControlRequest) -> ControlReply,
    ) -> Result<usize, ControlError> {
        let failed = |step: &'static str, source: BoxError| ControlError::Service {
            service: self.service.clone(),
            step,
            source,
        };
        let mut answered = 0;
        while let Some(request) = self
            .server
            .receive()
            .map_err(|e| failed("receive a request", e.into()))?
        {
            let reply = match serde_json::from_slice::<ControlRequest>(request.payload()) {
                Ok(parsed) => answer(parsed),
                Err(e) => ControlReply::Error {
                    message: format!("not a control request: {e}"),
                },
            };
            let bytes =
                serde_json::to_vec(&reply).map_err(|e| failed("serialise the reply", e.into()))?;
            let response = request
                .loan_slice_uninit(bytes.len())
                .map_err(|e| failed("loan the reply", e.into()))?;
            response
                .write_from_slice(&bytes)
                .send()
                .map_err(|e| failed("send the reply", e.into()))?;
            answered += 1;
        }
        Ok(answered)
    }
}

/// Sends `request` to the host of run `run` and waits up to `timeout` for the reply.
pub fn send(
    run: &str,
    request: &ControlRequest,
    timeout: Duration,
) -> Result<ControlReply, ControlError> {
    let service = deformgen_ipc_schemas::services::service_name(run, "control");
    let failed = |step: &'static str, source: BoxError| ControlError::Service {
        service: service.clone(),
        step,
        source,
    };
    let node = super::node("deformgen-control").map_err(|source| ControlError::Node {
        service: service.clone(),
        source,
    })?;
    let name = super::parse_service_name(&service)?;
    let no_host = || ControlError::NoHost {
        service: service.clone(),
        run: run.into(),
    };
    let port_factory = match node
        .service_builder(&name)
        .request_response::<[u8], [u8]>()
        .open()
    {
        Ok(f) => f,
        Err(RequestResponseOpenError::DoesNotExist) => return Err(no_host()),
        Err(e) => return Err(failed("open the service", e.into())),
    };
    if port_factory.dynamic_config().number_of_servers() == 0 {
        super::clean_dead_nodes(&node);
        return Err(no_host());
    }
    let bytes =
        serde_json::to_vec(request).map_err(|e| failed("serialise the request", e.into()))?;
    if bytes.len() > MAX_REQUEST_BYTES {
        return Err(ControlError::TooLarge { bytes: bytes.len() });
    }
    let client = port_factory
        .client_builder()
        .initial_max_slice_len(bytes.len())
        .create()
        .map_err(|e| failed("create a client", e.into()))?;
    let loaned = client
        .loan_slice_uninit(bytes.len())
        .map_err(|e| failed("loan the request", e.into()))?;
    let pending = loaned
        .write_from_slice(&bytes)
        .send()
        .map_err(|e| failed("send the request", e.into()))?;
    let started = Instant::now();
    loop {
        if let Some(reply) = pending
            .receive()
            .map_err(|e| failed("receive the reply", e.into()))?
        {
            return serde_json::from_slice(reply.payload()).map_err(ControlError::BadReply);
        }
        if started.elapsed() > timeout {
            return Err(ControlError::Timeout(timeout));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}
