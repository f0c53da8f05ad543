//! The iceoryx2 services a running host offers, their names and payloads.
//! Each payload is `#[repr(C)]` with an explicit type name, which iceoryx2
//! compares (with size and alignment) when a peer opens the service; the
//! Python package `deformgen-policy` mirrors them with `ctypes`.

pub mod control;
pub mod layout;
pub mod particles;
pub mod plugin;
pub mod policy;
pub mod text;

/// The name of `service` (`particles`, `policy`, `control` or `plugin/<name>`) of the host run `run`.
pub fn service_name(run: &str, service: &str) -> String {
    format!("deformgen/{run}/{service}")
}

#[cfg(test)]
mod tests {
    #[test]
    fn names_carry_the_run() {
        assert_eq!(super::service_name("a", "policy"), "deformgen/a/policy");
    }
}
