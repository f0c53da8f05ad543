//! The host's client of a policy server over `deformgen/<run>/policy`:
//! both images are drawn straight into one loaned request, and the action
//! chunk is read from the response in place.

use std::time::{Duration, Instant};

use deformgen_ipc_schemas::services::policy::{
    PolicyRequestHeader, PolicyResponseHeader, PolicyStatus, RequestElement, ResponseElement,
};
use iceoryx2::port::client::Client;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::request_response::PortFactory as RequestResponseFactory;

use crate::error::BoxError;
use crate::policy::{PolicyAnswer, PolicyClient, PolicyError, check_chunk};

type PolicyPort = Client<
    ipc::Service,
    [RequestElement],
    PolicyRequestHeader,
    [ResponseElement],
    PolicyResponseHeader,
>;
type PolicyService = RequestResponseFactory<
    ipc::Service,
    [RequestElement],
    PolicyRequestHeader,
    [ResponseElement],
    PolicyResponseHeader,
>;

/// How long to spin before sleeping between polls for the answer.
const SPIN: Duration = Duration::from_millis(2);

/// A connection to one policy service.
pub struct Iox2Policy {
    node: Node<ipc::Service>,
    service: String,
    port_factory: PolicyService,
    client: PolicyPort,
    timeout: Duration,
    round_trip: Duration,
}

impl Iox2Policy {
    /// Opens the service `service` for observations of `payload_bytes`
    /// (images and keypoints), waiting at most `timeout` for each answer. A
    /// missing service, one without a server, and one of another layout
    /// are refused here.
    pub fn connect(
        service: &str,
        payload_bytes: usize,
        timeout: Duration,
    ) -> Result<Self, PolicyError> {
        let connect_error = |detail: &str, source: BoxError| PolicyError::Connect {
            target: service.into(),
            detail: detail.into(),
            source: Some(source),
        };
        let node = super::node("deformgen-eval")
            .map_err(|e| connect_error("joining iceoryx2", e.into()))?;
        let name = super::parse_service_name(service)
            .map_err(|e| connect_error("the service name", e.into()))?;
        let opened = node
            .service_builder(&name)
            .request_response::<[RequestElement], [ResponseElement]>()
            .request_user_header::<PolicyRequestHeader>()
            .response_user_header::<PolicyResponseHeader>()
            .open();
        let port_factory = match opened {
            Ok(f) => f,
            Err(RequestResponseOpenError::DoesNotExist) => {
                return Err(PolicyError::Missing {
                    service: service.into(),
                });
            }
            Err(RequestResponseOpenError::IncompatibleRequestOrResponseType) => {
                return Err(PolicyError::Incompatible {
                    service: service.into(),
                    detail: "the request or response type names, sizes or alignments differ".into(),
                });
            }
            Err(e) => return Err(connect_error("opening the service", e.into())),
        };
        if port_factory.dynamic_config().number_of_servers() == 0 {
            super::clean_dead_nodes(&node);
            if port_factory.dynamic_config().number_of_servers() == 0 {
                return Err(PolicyError::Missing {
                    service: service.into(),
                });
            }
        }
        let client = port_factory
            .client_builder()
            .initial_max_slice_len(payload_bytes.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| connect_error("creating a client", e.into()))?;
        Ok(Self {
            node,
            service: service.into(),
            port_factory,
            client,
            timeout,
            round_trip: Duration::ZERO,
        })
    }

    /// Why no answer came in time: the server died (once dead nodes are
    /// cleaned, the service has no server left) or it hangs.
    fn no_answer(&self) -> PolicyError {
        super::clean_dead_nodes(&self.node);
        if self.port_factory.dynamic_config().number_of_servers() == 0 {
            PolicyError::Gone {
                detail: format!(
                    "the process serving '{}' died (no server is left on the service)",
                    self.service
                ),
                source: None,
            }
        } else {
            PolicyError::Timeout {
                ms: self.timeout.as_millis() as u64,
            }
        }
    }
}

impl PolicyClient for Iox2Policy {
    fn last_round_trip(&self) -> Duration {
        self.round_trip
    }

    fn act(
        &mut self,
        header: &PolicyRequestHeader,
        environment: &[f32],
        draw: &mut dyn FnMut(&mut [u8], &mut [u8]),
    ) -> Result<PolicyAnswer, PolicyError> {
        let transport = |step: &str, source: BoxError| PolicyError::Gone {
            detail: format!("'{}': {step}", self.service),
            source: Some(source),
        };
        let mut request = self
            .client
            .loan_slice(header.payload_bytes())
            .map_err(|e| transport("loaning the request", e.into()))?;
        *request.user_header_mut() = *header;
        let payload = request.payload_mut();
        if header.camera_count > 0 {
            let (front, wrist) =
                payload[..header.images_bytes()].split_at_mut(header.image_bytes());
            draw(front, wrist);
        }
        header.write_environment(payload, environment);
        let started = Instant::now();
        let pending = request
            .send()
            .map_err(|e| transport("sending the request", e.into()))?;
        loop {
            // Read the connection state first: a server sends its answer
            // before it lets the request go, so an answer sent before a
            // disconnect is still received below.
            let connected = pending.is_connected();
            if let Some(response) = pending
                .receive()
                .map_err(|e| transport("receiving the answer", e.into()))?
            {
                let result = read_response(response.user_header(), response.payload());
                self.round_trip = started.elapsed();
                return result;
            }
            if !connected {
                return Err(PolicyError::Gone {
                    detail: format!(
                        "the server of '{}' disconnected (it stopped or died)",
                        self.service
                    ),
                    source: None,
                });
            }
            let waited = started.elapsed();
            if waited > self.timeout {
                return Err(self.no_answer());
            }
            if waited < SPIN {
                std::thread::yield_now();
            } else {
                std::thread::sleep(Duration::from_micros(50));
            }
        }
    }
}

/// The answer a policy server's response carries: `header` and the
/// `payload` of actions it describes, checked.
pub fn read_response(
    header: &PolicyResponseHeader,
    payload: &[f32],
) -> Result<PolicyAnswer, PolicyError> {
    match PolicyStatus::from_code(header.status) {
        Some(PolicyStatus::Actions) => {
            check_chunk(payload, header.horizon as usize, header.action_dim as usize)
                .map(PolicyAnswer::Actions)
        }
        Some(PolicyStatus::Done) => Ok(PolicyAnswer::Done),
        Some(PolicyStatus::Error) => Err(PolicyError::Server(header.message())),
        None => Err(PolicyError::Malformed(format!(
            "unknown status code {}",
            header.status
        ))),
    }
}
