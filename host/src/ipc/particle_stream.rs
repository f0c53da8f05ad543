//! The host's publisher on `deformgen/<run>/particles`: each frame's
//! positions are written once, in the task's original particle order,
//! into a loaned sample that every subscriber then reads in place.

use deformgen_ipc_schemas::services::particles::{ParticleElement, ParticleFrameHeader};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::prelude::*;
use thiserror::Error;

use crate::error::BoxError;

use crate::sim::body::{Body, ParticleState};

/// Frames a subscriber can fall behind before the oldest are dropped.
pub const SUBSCRIBER_BUFFER: usize = 512;
/// Subscribers the stream serves at once.
pub const MAX_SUBSCRIBERS: usize = 8;

/// Why the particle stream failed.
#[derive(Debug, Error)]
pub enum StreamError {
    /// The service name is not one iceoryx2 takes.
    #[error(transparent)]
    Name(#[from] super::ServiceNameError),
    /// The service could not be created or opened, or its publisher made.
    #[error("particle stream '{service}': could not {step}")]
    Service {
        /// The service name.
        service: String,
        /// What was being done.
        step: &'static str,
        /// iceoryx2's reason.
        #[source]
        source: BoxError,
    },
    /// A frame could not be sent.
    #[error("particle stream: could not publish a frame")]
    Publish(#[source] BoxError),
}

/// The publisher of one host's particle frames.
pub struct ParticleStream {
    publisher: Publisher<ipc::Service, [ParticleElement], ParticleFrameHeader>,
}

impl ParticleStream {
    /// Offers `service` from `node` for frames of `particles` particles.
    pub fn create(
        node: &Node<ipc::Service>,
        service: &str,
        particles: usize,
    ) -> Result<Self, StreamError> {
        let failed = |step: &'static str, source: BoxError| StreamError::Service {
            service: service.into(),
            step,
            source,
        };
        let name = super::parse_service_name(service)?;
        let port_factory = node
            .service_builder(&name)
            .publish_subscribe::<[ParticleElement]>()
            .user_header::<ParticleFrameHeader>()
            .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
            .max_subscribers(MAX_SUBSCRIBERS)
            .history_size(0)
            .enable_safe_overflow(true)
            .open_or_create()
            .map_err(|e| failed("open or create the service", e.into()))?;
        let publisher = port_factory
            .publisher_builder()
            .initial_max_slice_len(3 * particles.max(1))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| failed("create its publisher", e.into()))?;
        Ok(Self { publisher })
    }

    /// Publishes `state` of `body` as frame `header.frame` (its particle
    /// count is set here).
    pub fn publish(
        &self,
        mut header: ParticleFrameHeader,
        body: &Body,
        state: &ParticleState,
    ) -> Result<(), StreamError> {
        let n = body.len();
        header.particle_count = n as u64;
        let mut sample = self
            .publisher
            .loan_slice_uninit(3 * n)
            .map_err(|e| StreamError::Publish(e.into()))?;
        *sample.user_header_mut() = header;
        let out = sample.payload_mut();
        for (slot, &original) in body.original_index().iter().enumerate() {
            let p = state.x[slot];
            let at = 3 * original as usize;
            out[at].write(p.x);
            out[at + 1].write(p.y);
            out[at + 2].write(p.z);
        }
        // SAFETY: `original_index` is a permutation of 0..n, so the loop
        // above wrote all 3n elements.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| StreamError::Publish(e.into()))?;
        Ok(())
    }
}
