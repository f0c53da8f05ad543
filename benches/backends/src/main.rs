//! One training step (forward, L1 loss, backward, AdamW update) of the two
//! `deformgen train` policies, on candle and on burn (ndarray backend),
//! median of 20 steps after 3 warm-up steps, batch 64. The keypoints MLP
//! takes 2 frames of the 8-D state and 32 keypoints (208 inputs) through
//! two hidden layers of 256 to a 50 x 8 action chunk; the image CNN takes
//! both cameras at 96 x 56 (6 channels) through three 4 x 4 stride-2
//! convolutions (16, 32, 64 channels) and, with the state, a hidden layer
//! of 256 to the same chunk.

mod burn_policies;
mod candle_policies;

use std::time::{Duration, Instant};

/// Batch size of every step.
pub const BATCH: usize = 64;
/// Inputs of the keypoints MLP: 2 frames of 8 + 96.
pub const KEYPOINT_INPUTS: usize = 2 * (8 + 96);
/// Outputs: a 50 x 8 chunk.
pub const CHUNK: usize = 50 * 8;
/// Image width and height.
pub const IMAGE: (usize, usize) = (96, 56);

/// The median of `steps` timed calls of `step` after 3 untimed ones.
pub fn median_step(steps: usize, mut step: impl FnMut()) -> Duration {
    for _ in 0..3 {
        step();
    }
    let mut times: Vec<Duration> = (0..steps)
        .map(|_| {
            let t = Instant::now();
            step();
            t.elapsed()
        })
        .collect();
    times.sort();
    times[times.len() / 2]
}

fn main() {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("one training step, batch {BATCH}, {threads} threads, median of 20 (ms)");
    println!("{:<10} {:>10} {:>10}", "policy", "candle", "burn");
    for policy in ["keypoints", "image"] {
        let candle = candle_policies::step_time(policy);
        let burn = burn_policies::step_time(policy);
        println!(
            "{policy:<10} {:>10.2} {:>10.2}",
            candle.as_secs_f64() * 1e3,
            burn.as_secs_f64() * 1e3
        );
    }
}
