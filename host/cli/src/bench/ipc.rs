//! `bench ipc`: round trips of one full observation (both camera images
//! and the state) to an action chunk, to Rust and Python echo servers over
//! iceoryx2 and over the OpenPI websocket; and closed-loop evaluation
//! frames per second.

use std::time::Duration;

use deformgen_ipc_schemas::services::policy::PolicyRequestHeader;

use crate::task::keypoints::DEFAULT_KEYPOINTS;

use crate::policy::{PolicyClient, PolicyError};

/// A valid state and action: the tool over the table, pointing down, half closed.
pub const HOLD: [f32; 8] = [0.4, 0.0, 0.2, 0.0, 1.0, 0.0, 0.0, 0.5];

/// Percentiles of one peer's round trips, in microseconds.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RoundTrips {
    /// The server: `rust` or `python`.
    pub peer: String,
    /// `iceoryx2` or `websocket`.
    pub transport: String,
    /// Timed round trips.
    pub count: usize,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
}

/// The benchmark's observation: two `size` images, the state and
/// [`DEFAULT_KEYPOINTS`] keypoints.
pub fn observation(size: (usize, usize)) -> PolicyRequestHeader {
    PolicyRequestHeader::new(0, 0, 0.0, HOLD, size, "benchmark").with_keypoints(DEFAULT_KEYPOINTS)
}

/// Sends `warmup + count` observations like `header` through `client`;
/// gives the timed round trips' (p50, p99) in microseconds.
pub fn measure(
    client: &mut dyn PolicyClient,
    header: &PolicyRequestHeader,
    count: usize,
    warmup: usize,
) -> Result<(f64, f64), PolicyError> {
    let environment = vec![0.0; 3 * header.keypoint_count as usize];
    let mut samples = Vec::with_capacity(count);
    for i in 0..warmup + count {
        // The images are drawn before the clock starts; the payload keeps
        // whatever it held.
        client.act(header, &environment, &mut |_, _| {})?;
        if i >= warmup {
            samples.push(client.last_round_trip());
        }
    }
    Ok((
        percentile(&mut samples, 0.5),
        percentile(&mut samples, 0.99),
    ))
}

/// The `q` quantile (nearest rank) of `samples` in microseconds.
pub fn percentile(samples: &mut [Duration], q: f64) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    samples.sort_unstable();
    let rank = ((q * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
    samples[rank - 1].as_secs_f64() * 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_take_the_nearest_rank() {
        let mut s: Vec<Duration> = (1..=100).map(Duration::from_micros).collect();
        assert_eq!(percentile(&mut s, 0.5), 50.0);
        assert_eq!(percentile(&mut s, 0.99), 99.0);
        assert!(percentile(&mut [], 0.5).is_nan());
    }
}
