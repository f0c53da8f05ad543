//! `deformgen/<run>/particles`: publish-subscribe of the object's particles.
//! Each sample is a [`ParticleFrameHeader`] and a `[f32]` payload of
//! `3 x particle_count` positions (x, y, z per particle, metres, in the
//! task's original particle order).

use iceoryx2::prelude::ZeroCopySend;

/// The payload's element type.
pub type ParticleElement = f32;

/// One frame's header.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, ZeroCopySend)]
#[type_name("deformgen::ParticleFrameHeader.v1")]
pub struct ParticleFrameHeader {
    /// The host's job that produced the frame (1, 2, ...).
    pub job: u64,
    /// The frame within the job.
    pub frame: u64,
    /// Simulated time since the job started, in seconds.
    pub sim_time: f64,
    /// Particles in the payload.
    pub particle_count: u64,
}
