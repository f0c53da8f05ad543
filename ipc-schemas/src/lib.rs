//! The contracts between the deformgen host, its plugins and external policy
//! servers: `#[repr(C)]` records, service names and the plugin ABI, and
//! nothing else.
//!
//! The plugin ABI is in [`plugin::abi`]; a plugin author implements
//! [`plugin::author::Perturb`] and calls [`export_perturb_plugin!`]. The
//! iceoryx2 services (particle stream, policy, control) and their payloads
//! are in `services` (feature `services`, on by default; plugins turn it
//! off and build without iceoryx2).

pub mod plugin;
#[cfg(feature = "services")]
pub mod services;
