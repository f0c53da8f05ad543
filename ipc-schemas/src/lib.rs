//! The contracts between the deformgen host, its plugins and external policy
//! servers: `#[repr(C)]` payloads, service names and the plugin ABI.
//!
//! The simulator (the first milestone) needs no contract yet; the plugin ABI
//! and the iceoryx2 payloads land here with the plugin host and the policy
//! services, and nothing else lives in this crate.
