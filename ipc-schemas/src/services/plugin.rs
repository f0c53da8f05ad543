//! `deformgen/<run>/plugin/<name>`: request-response between the host
//! (client) and a plugin process (server), for both kinds of plugin. A
//! request is a [`PluginRequestHeader`] and one `[f32]` payload the host
//! writes once, straight into the loan: for a perturbation the source and
//! rest positions, for a warp the source and target positions and the
//! trajectory, then the parameters' UTF-8 bytes (`params_len` of them,
//! packed into the floats' storage). A response is a
//! [`PluginResponseHeader`] and a `[f32]` payload: the edited positions,
//! the plan's steps or the warped trajectory, read in place.
//!
//! A process that starts serving under a name first sends a
//! [`RequestKind::Retire`] to the server already there, which answers and
//! stops serving: the newest process takes the name's next job.

use iceoryx2::prelude::ZeroCopySend;

use super::text::{read_text, write_text};

/// Bytes of the plugin's name and version in a response.
pub const LABEL_BYTES: usize = 64;
/// Bytes of the message a response carries.
pub const MESSAGE_BYTES: usize = 256;
/// Floats of one plan step: translation x, y, z, yaw, gripper.
pub const PLAN_STEP_FLOATS: usize = 5;
/// Floats of one trajectory frame: x, y, z, qw, qx, qy, qz, gripper.
pub const FRAME_FLOATS: usize = 8;

/// The request and response payloads' element type.
pub type PluginElement = f32;

/// What a request asks.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RequestKind {
    /// The plugin's kind, name, version and instance; no payload.
    Describe = 0,
    /// One perturbed state.
    Perturb = 1,
    /// One warped trajectory.
    Warp = 2,
    /// Stop serving: a newer process takes the name.
    Retire = 3,
}

/// What a response holds.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResponseKind {
    /// The answer to [`RequestKind::Describe`]; no payload.
    Description = 0,
    /// The edited positions (`count` particles, x, y, z each).
    Edited = 1,
    /// Gripper steps to execute (`count` of [`PLAN_STEP_FLOATS`]).
    Plan = 2,
    /// The warped trajectory (`count` frames of [`FRAME_FLOATS`]).
    Warped = 3,
    /// The server stops serving; no payload.
    Retired = 4,
}

/// Whether the call succeeded.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ResponseStatus {
    /// The payload holds the answer.
    Ok = 0,
    /// The plugin refused or failed; `message` says why.
    Error = 1,
    /// The plugin panicked or raised; `message` holds what it said.
    Panic = 2,
}

macro_rules! from_code {
    ($ty:ident: $($variant:ident),*) => {
        impl $ty {
            /// The value of a raw code, `None` for an unknown one.
            pub fn from_code(code: u32) -> Option<Self> {
                [$(Self::$variant),*].into_iter().find(|v| *v as u32 == code)
            }
        }
    };
}
from_code!(RequestKind: Describe, Perturb, Warp, Retire);
from_code!(ResponseKind: Description, Edited, Plan, Warped, Retired);
from_code!(ResponseStatus: Ok, Error, Panic);

impl ResponseKind {
    /// Floats of one entry of the payload (a particle, a plan step, a
    /// frame); 0 for the kinds without a payload.
    pub fn entry_floats(self) -> usize {
        match self {
            Self::Edited => 3,
            Self::Plan => PLAN_STEP_FLOATS,
            Self::Warped => FRAME_FLOATS,
            Self::Description | Self::Retired => 0,
        }
    }
}

/// One plugin call's header.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, ZeroCopySend)]
#[type_name("deformgen::PluginRequestHeader.v1")]
pub struct PluginRequestHeader {
    /// A [`RequestKind`] code.
    pub kind: u32,
    /// Bytes of parameters (JSON) after the floats of the payload.
    pub params_len: u32,
    /// The host's job (state) counter of this connection.
    pub job: u64,
    /// The state's index in the run.
    pub index: u64,
    /// The state's seed.
    pub seed: u64,
    /// Particles of each state in the payload.
    pub particles: u64,
    /// Frames of the trajectory in the payload (warps; 0 otherwise).
    pub frames: u64,
    /// Tool centre point at the grasp, metres (perturbations).
    pub grasp: [f32; 3],
    /// Height of the table top, metres (perturbations).
    pub table_height: f32,
}

impl PluginRequestHeader {
    /// Floats of the states and trajectory, before the parameters.
    pub fn data_floats(&self) -> usize {
        let particles = self.particles as usize;
        match RequestKind::from_code(self.kind) {
            Some(RequestKind::Perturb) => 6 * particles,
            Some(RequestKind::Warp) => 6 * particles + FRAME_FLOATS * self.frames as usize,
            _ => 0,
        }
    }

    /// Floats of the whole payload: the data, then the parameters' bytes
    /// rounded up to whole floats.
    pub fn payload_floats(&self) -> usize {
        self.data_floats() + (self.params_len as usize).div_ceil(4)
    }

    /// Writes `params` into their place after the data in `payload`.
    pub fn write_params(&self, payload: &mut [f32], params: &str) {
        let words = &mut payload[self.data_floats()..self.payload_floats()];
        for (word, bytes) in words.iter_mut().zip(params.as_bytes().chunks(4)) {
            let mut le = [0u8; 4];
            le[..bytes.len()].copy_from_slice(bytes);
            *word = f32::from_le_bytes(le);
        }
    }

    /// The parameters in `payload`, or why the payload cannot hold them.
    pub fn read_params(&self, payload: &[f32]) -> Result<String, String> {
        let words = payload
            .get(self.data_floats()..self.payload_floats())
            .ok_or_else(|| {
                format!(
                    "the payload holds {} floats; the header says {}",
                    payload.len(),
                    self.payload_floats()
                )
            })?;
        let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
        String::from_utf8(bytes[..self.params_len as usize].to_vec())
            .map_err(|_| "the parameters are not UTF-8".to_string())
    }
}

/// One plugin answer's header.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("deformgen::PluginResponseHeader.v1")]
pub struct PluginResponseHeader {
    /// A [`ResponseStatus`] code.
    pub status: u32,
    /// A [`ResponseKind`] code.
    pub kind: u32,
    /// Particles, plan steps or frames in the payload (see [`ResponseKind`]).
    pub count: u64,
    /// Identifies the serving process: a new process under a name gives a new one.
    pub instance: u64,
    /// The plugin's kind code (1 perturb, 2 warp, as in the library ABI).
    pub plugin_kind: u32,
    /// Bytes of `name` in use.
    pub name_len: u32,
    /// Bytes of `version` in use.
    pub version_len: u32,
    /// Bytes of `message` in use.
    pub message_len: u32,
    /// The plugin's name, UTF-8.
    pub name: [u8; LABEL_BYTES],
    /// The plugin's version, UTF-8.
    pub version: [u8; LABEL_BYTES],
    /// A message, UTF-8 (the error for a failed call).
    pub message: [u8; MESSAGE_BYTES],
}

impl Default for PluginResponseHeader {
    fn default() -> Self {
        Self {
            status: ResponseStatus::Ok as u32,
            kind: ResponseKind::Description as u32,
            count: 0,
            instance: 0,
            plugin_kind: 0,
            name_len: 0,
            version_len: 0,
            message_len: 0,
            name: [0; LABEL_BYTES],
            version: [0; LABEL_BYTES],
            message: [0; MESSAGE_BYTES],
        }
    }
}

impl PluginResponseHeader {
    /// A header from the plugin of kind code `plugin_kind`, `name` and
    /// `version`, running as `instance`, saying `status` with `kind` and
    /// `count` entries (and `message`).
    pub fn new(
        (plugin_kind, name, version, instance): (u32, &str, &str, u64),
        status: ResponseStatus,
        (kind, count): (ResponseKind, usize),
        message: &str,
    ) -> Self {
        let mut header = Self {
            status: status as u32,
            kind: kind as u32,
            count: count as u64,
            instance,
            plugin_kind,
            ..Self::default()
        };
        header.name_len = write_text(&mut header.name, name);
        header.version_len = write_text(&mut header.version, version);
        header.message_len = write_text(&mut header.message, message);
        header
    }

    /// Floats the payload should hold for its kind and count.
    pub fn payload_floats(&self) -> usize {
        ResponseKind::from_code(self.kind).map_or(0, |k| k.entry_floats() * self.count as usize)
    }

    /// The plugin's name.
    pub fn name(&self) -> String {
        read_text(&self.name, self.name_len)
    }

    /// The plugin's version.
    pub fn version(&self) -> String {
        read_text(&self.version, self.version_len)
    }

    /// The message.
    pub fn message(&self) -> String {
        read_text(&self.message, self.message_len)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_after_the_data() {
        let header = PluginRequestHeader {
            kind: RequestKind::Warp as u32,
            params_len: "{\"k\":5é}".len() as u32,
            particles: 2,
            frames: 3,
            ..Default::default()
        };
        assert_eq!(header.data_floats(), 12 + 24);
        assert_eq!(header.payload_floats(), 36 + 3);
        let mut payload = vec![1.0f32; header.payload_floats()];
        header.write_params(&mut payload, "{\"k\":5é}");
        assert_eq!(payload[35], 1.0, "the data is left alone");
        assert_eq!(header.read_params(&payload).unwrap(), "{\"k\":5é}");
        assert!(
            header
                .read_params(&payload[..30])
                .unwrap_err()
                .contains("30 floats")
        );
    }

    #[test]
    fn codes_round_trip_and_sizes_follow_the_kind() {
        for k in [
            RequestKind::Describe,
            RequestKind::Perturb,
            RequestKind::Warp,
            RequestKind::Retire,
        ] {
            assert_eq!(RequestKind::from_code(k as u32), Some(k));
        }
        assert_eq!(ResponseKind::from_code(9), None);
        assert_eq!(
            ResponseStatus::from_code(ResponseStatus::Panic as u32),
            Some(ResponseStatus::Panic)
        );
        let h = PluginResponseHeader::new(
            (2, "local-rigid", "0.3.0", 7),
            ResponseStatus::Ok,
            (ResponseKind::Warped, 10),
            "",
        );
        assert_eq!(
            (h.payload_floats(), h.name(), h.version()),
            (80, "local-rigid".into(), "0.3.0".into())
        );
        let plan = PluginResponseHeader::new(
            (1, "d", "1", 0),
            ResponseStatus::Ok,
            (ResponseKind::Plan, 4),
            "",
        );
        assert_eq!(plan.payload_floats(), 20);
    }
}
