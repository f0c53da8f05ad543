//! What the evaluation loop asks of a policy, whatever carries it: one
//! observation out, one checked action chunk (or the end) back.

use deformgen_ipc_schemas::services::policy::{ACTION_DIM, PolicyRequestHeader};
use thiserror::Error;

use crate::error::BoxError;
use crate::robot::controller::parse_command;

/// What a policy answered.
#[derive(Clone, Debug, PartialEq)]
pub enum PolicyAnswer {
    /// Actions to execute in order, every one checked.
    Actions(Vec<[f32; ACTION_DIM]>),
    /// The policy ends the episode; it is judged now.
    Done,
}

/// Why a policy gave no usable answer.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// No server offers the service.
    #[error(
        "no policy server offers the iceoryx2 service '{service}': start the server first (for example `python -m deformgen_policy.replay --service {service} DATASET`)"
    )]
    Missing {
        /// The service name.
        service: String,
    },
    /// The service exists with payloads of another layout.
    #[error(
        "the policy service '{service}' carries payloads of another layout ({detail}): install the Python package that matches this host (`pip install plugins/policy-python`) or fix the ctypes mirrors to match `deformgen schemas`"
    )]
    Incompatible {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        detail: String,
    },
    /// The server could not be reached.
    #[error("could not connect to the policy at {target}: {detail}")]
    Connect {
        /// The service or address.
        target: String,
        /// What failed.
        detail: String,
        /// The transport's reason, if it gave one.
        #[source]
        source: Option<BoxError>,
    },
    /// No answer in time.
    #[error("the policy server did not answer within {ms} ms")]
    Timeout {
        /// The timeout.
        ms: u64,
    },
    /// The server went away mid-episode.
    #[error("the policy server went away: {detail}")]
    Gone {
        /// What was seen.
        detail: String,
        /// The transport's reason, if it gave one.
        #[source]
        source: Option<BoxError>,
    },
    /// The server answered with an error.
    #[error("the policy server reported an error: {0}")]
    Server(String),
    /// The answer does not have the protocol's shape.
    #[error("the policy's answer is malformed: {0}")]
    Malformed(String),
    /// An action that the robot must not receive.
    #[error("action {index} of the chunk is invalid: {reason}")]
    BadAction {
        /// Its index in the chunk.
        index: usize,
        /// Why.
        reason: String,
    },
}

/// A policy the evaluation loop can ask.
pub trait PolicyClient {
    /// Sends the observation `header` with the object keypoints'
    /// positions `environment` (`3 x header.keypoint_count`) and, if the
    /// header has cameras, the images `draw` paints into the (front, wrist)
    /// buffers, and waits for the answer.
    fn act(
        &mut self,
        header: &PolicyRequestHeader,
        environment: &[f32],
        draw: &mut dyn FnMut(&mut [u8], &mut [u8]),
    ) -> Result<PolicyAnswer, PolicyError>;

    /// The last answered observation's round trip: from the moment it
    /// started to leave (drawn, so sent as is or serialised) to its checked
    /// answer.
    fn last_round_trip(&self) -> std::time::Duration;
}

/// Checks a chunk of `horizon` actions of `action_dim` components each,
/// row-major in `values`: the shape, and every action as a robot command
/// (finite, unit quaternion, gripper in [0, 1]).
pub fn check_chunk(
    values: &[f32],
    horizon: usize,
    action_dim: usize,
) -> Result<Vec<[f32; ACTION_DIM]>, PolicyError> {
    if action_dim != ACTION_DIM {
        return Err(PolicyError::Malformed(format!(
            "actions have {action_dim} components; deformgen's have {ACTION_DIM} (x, y, z, qw, qx, qy, qz, gripper)"
        )));
    }
    if horizon == 0 {
        return Err(PolicyError::Malformed("the action chunk is empty".into()));
    }
    if horizon.checked_mul(action_dim) != Some(values.len()) {
        return Err(PolicyError::Malformed(format!(
            "{} values for {horizon} actions of {action_dim}",
            values.len()
        )));
    }
    values
        .chunks_exact(ACTION_DIM)
        .enumerate()
        .map(|(index, row)| {
            let action: [f32; ACTION_DIM] = row.try_into().expect("rows have ACTION_DIM values");
            parse_command(&action).map_err(|e| PolicyError::BadAction {
                index,
                reason: e.to_string(),
            })?;
            Ok(action)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: [f32; 8] = [0.4, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, 0.5];

    #[test]
    fn good_chunks_pass_and_bad_ones_say_why() {
        let two: Vec<f32> = GOOD.iter().chain(GOOD.iter()).copied().collect();
        assert_eq!(check_chunk(&two, 2, 8).unwrap(), vec![GOOD, GOOD]);
        let e = check_chunk(&two[..14], 2, 7).unwrap_err().to_string();
        assert!(e.contains("7 components"), "{e}");
        let e = check_chunk(&two[..8], 2, 8).unwrap_err().to_string();
        assert!(e.contains("8 values for 2 actions"), "{e}");
        let mut nan = two.clone();
        nan[9] = f32::NAN;
        let e = check_chunk(&nan, 2, 8).unwrap_err().to_string();
        assert!(e.contains("action 1") && e.contains("NaN"), "{e}");
        let mut skew = two;
        skew[4] = 2.0;
        let e = check_chunk(&skew, 2, 8).unwrap_err().to_string();
        assert!(e.contains("action 0") && e.contains("norm"), "{e}");
        assert!(check_chunk(&[], 0, 8).is_err());
    }
}
