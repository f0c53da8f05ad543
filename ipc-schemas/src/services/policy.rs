//! `deformgen/<run>/policy`: request-response between the host (client) and
//! a policy server. A request is a [`PolicyRequestHeader`] and one `[u8]`
//! payload holding the camera images back to back (front, then wrist, each
//! height x width x 3 RGB; none when evaluated without cameras), so the
//! renderer draws straight into the loan and the server reads them in
//! place, then the object keypoints' positions (`3 x keypoint_count`
//! little-endian float32, x, y, z of each, in the robot base frame). A
//! response is a [`PolicyResponseHeader`] and a `[f32]` payload of
//! `horizon x action_dim` actions, row-major.

use iceoryx2::prelude::ZeroCopySend;

use super::text::{read_text, write_text};

/// Components of the robot state and of an action: x, y, z, qw, qx, qy, qz, gripper.
pub const STATE_DIM: usize = 8;
/// Components of one action (the same convention as the state).
pub const ACTION_DIM: usize = 8;
/// The cameras of a request, in payload order.
pub const CAMERAS: [&str; 2] = ["front", "wrist"];
/// Bytes of the task instruction a request carries.
pub const TASK_TEXT_BYTES: usize = 256;
/// Bytes of the message a response carries.
pub const MESSAGE_BYTES: usize = 256;

/// The request payload's element type.
pub type RequestElement = u8;
/// The response payload's element type.
pub type ResponseElement = f32;

/// One observation's header.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("deformgen::PolicyRequestHeader.v2")]
pub struct PolicyRequestHeader {
    /// The evaluation episode.
    pub episode: u64,
    /// The frame within the episode (30 Hz).
    pub frame: u64,
    /// Simulated time since the episode started, in seconds.
    pub sim_time: f64,
    /// The executed robot state.
    pub state: [f32; STATE_DIM],
    /// Image width in pixels (both cameras).
    pub image_width: u32,
    /// Image height in pixels (both cameras).
    pub image_height: u32,
    /// Images in the payload ([`CAMERAS`] order).
    pub camera_count: u32,
    /// Bytes of `task` in use.
    pub task_len: u32,
    /// The task instruction, UTF-8.
    pub task: [u8; TASK_TEXT_BYTES],
    /// Object keypoints whose positions follow the images in the payload.
    pub keypoint_count: u64,
}

impl Default for PolicyRequestHeader {
    fn default() -> Self {
        Self::new(0, 0, 0.0, [0.0; STATE_DIM], (0, 0), "")
    }
}

impl PolicyRequestHeader {
    /// A header for `episode`/`frame` with `state`, both cameras at
    /// `width` x `height`, and the instruction `task` (cut to fit); no
    /// keypoints (see [`PolicyRequestHeader::with_keypoints`]), and no
    /// cameras if the size is 0 x 0.
    pub fn new(
        episode: u64,
        frame: u64,
        sim_time: f64,
        state: [f32; STATE_DIM],
        (width, height): (usize, usize),
        task: &str,
    ) -> Self {
        let mut header = Self {
            episode,
            frame,
            sim_time,
            state,
            image_width: width as u32,
            image_height: height as u32,
            camera_count: if width * height > 0 {
                CAMERAS.len() as u32
            } else {
                0
            },
            task_len: 0,
            task: [0; TASK_TEXT_BYTES],
            keypoint_count: 0,
        };
        header.task_len = write_text(&mut header.task, task);
        header
    }

    /// The same header with `count` keypoints in the payload.
    pub fn with_keypoints(self, count: usize) -> Self {
        Self {
            keypoint_count: count as u64,
            ..self
        }
    }

    /// Bytes of one camera's image.
    pub fn image_bytes(&self) -> usize {
        self.image_width as usize * self.image_height as usize * 3
    }

    /// Bytes of all the images.
    pub fn images_bytes(&self) -> usize {
        self.image_bytes() * self.camera_count as usize
    }

    /// Bytes of the keypoints' positions.
    pub fn environment_bytes(&self) -> usize {
        self.keypoint_count as usize * 3 * std::mem::size_of::<f32>()
    }

    /// Bytes of the whole payload.
    pub fn payload_bytes(&self) -> usize {
        self.images_bytes() + self.environment_bytes()
    }

    /// Writes the keypoints' positions `values` into their place in `payload`, after the images.
    pub fn write_environment(&self, payload: &mut [u8], values: &[f32]) {
        let place = &mut payload[self.images_bytes()..self.payload_bytes()];
        for (bytes, value) in place.chunks_exact_mut(4).zip(values) {
            bytes.copy_from_slice(&value.to_le_bytes());
        }
    }

    /// The keypoints' positions in `payload`, or why the payload cannot hold them.
    pub fn read_environment(&self, payload: &[u8]) -> Result<Vec<f32>, String> {
        let place = payload
            .get(self.images_bytes()..self.payload_bytes())
            .ok_or_else(|| {
                format!(
                    "the payload holds {} bytes; the header says {}",
                    payload.len(),
                    self.payload_bytes()
                )
            })?;
        Ok(place
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }

    /// The task instruction.
    pub fn task(&self) -> String {
        read_text(&self.task, self.task_len)
    }
}

/// What a response says.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolicyStatus {
    /// The payload holds `horizon` actions to execute.
    Actions = 0,
    /// The policy considers the episode finished; it is judged now.
    Done = 1,
    /// The policy failed; `message` says why and the episode fails.
    Error = 2,
}

impl PolicyStatus {
    /// The status of a raw code, `None` for an unknown one.
    pub fn from_code(code: u32) -> Option<Self> {
        [Self::Actions, Self::Done, Self::Error]
            .into_iter()
            .find(|s| *s as u32 == code)
    }
}

/// One action chunk's header.
#[repr(C)]
#[derive(Clone, Copy, Debug, ZeroCopySend)]
#[type_name("deformgen::PolicyResponseHeader.v1")]
pub struct PolicyResponseHeader {
    /// A [`PolicyStatus`] code.
    pub status: u32,
    /// Actions in the payload.
    pub horizon: u32,
    /// Components per action ([`ACTION_DIM`]).
    pub action_dim: u32,
    /// Bytes of `message` in use.
    pub message_len: u32,
    /// A message, UTF-8 (the error for [`PolicyStatus::Error`]).
    pub message: [u8; MESSAGE_BYTES],
}

impl Default for PolicyResponseHeader {
    fn default() -> Self {
        Self::new(PolicyStatus::Actions, 0, ACTION_DIM, "")
    }
}

impl PolicyResponseHeader {
    /// A header for `horizon` actions of `action_dim` components.
    pub fn new(status: PolicyStatus, horizon: usize, action_dim: usize, message: &str) -> Self {
        let mut header = Self {
            status: status as u32,
            horizon: horizon as u32,
            action_dim: action_dim as u32,
            message_len: 0,
            message: [0; MESSAGE_BYTES],
        };
        header.message_len = write_text(&mut header.message, message);
        header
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
    fn request_sizes_follow_the_images() {
        let h = PolicyRequestHeader::new(1, 2, 0.5, [0.0; 8], (848, 480), "route the rope");
        assert_eq!(h.image_bytes(), 848 * 480 * 3);
        assert_eq!(h.payload_bytes(), 2 * 848 * 480 * 3);
        assert_eq!(h.task(), "route the rope");
        let h = h.with_keypoints(32);
        assert_eq!(h.payload_bytes(), 2 * 848 * 480 * 3 + 32 * 12);
        let blind = PolicyRequestHeader::new(1, 2, 0.5, [0.0; 8], (0, 0), "").with_keypoints(4);
        assert_eq!((blind.camera_count, blind.payload_bytes()), (0, 48));
        let values: Vec<f32> = (0..12).map(|v| v as f32 * 0.25).collect();
        let mut payload = vec![0u8; 48];
        blind.write_environment(&mut payload, &values);
        assert_eq!(blind.read_environment(&payload).unwrap(), values);
        assert!(
            blind
                .read_environment(&payload[..40])
                .unwrap_err()
                .contains("40 bytes")
        );
    }

    #[test]
    fn status_codes_round_trip() {
        for s in [
            PolicyStatus::Actions,
            PolicyStatus::Done,
            PolicyStatus::Error,
        ] {
            assert_eq!(PolicyStatus::from_code(s as u32), Some(s));
        }
        assert_eq!(PolicyStatus::from_code(7), None);
    }
}
