//! What an evaluation writes: one JSON line per episode as it ends, and a
//! summary with the success rate and its 95% Wilson interval.

use serde::{Deserialize, Serialize};

use crate::task::outcome::rates_by_rule;

/// One episode's result (a line of `episodes.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// The episode (from 0).
    pub episode: u64,
    /// The index of the start state in the states folder.
    pub state: u64,
    /// Whether the task's criterion holds.
    pub success: bool,
    /// Frames executed.
    pub frames: usize,
    /// Observations sent.
    pub requests: usize,
    /// Why it failed, when it did not run to its end (policy fault, bad
    /// action, refused command, divergence).
    pub reason: Option<String>,
    /// Whether the policy or its server caused the failure (no answer, an
    /// error, a malformed chunk or an invalid action).
    pub policy_fault: bool,
    /// The task's verdict (null when the episode was cut short).
    pub outcome: serde_json::Value,
    /// Seconds of wall time.
    pub wall_s: f64,
    /// Seconds of the policy's round trips (from each observation drawn to
    /// its checked answer).
    pub policy_s: f64,
    /// Frames the arm held still because an action's pose failed the
    /// released IK check (the released protocol; 0 otherwise).
    #[serde(default)]
    pub held_frames: u64,
}

impl EpisodeResult {
    /// The result of episode `episode` from state `state` before it has run:
    /// no frames, no verdict, no success.
    pub fn start(episode: u64, state: u64) -> Self {
        Self {
            episode,
            state,
            success: false,
            frames: 0,
            requests: 0,
            reason: None,
            policy_fault: false,
            outcome: serde_json::Value::Null,
            wall_s: 0.0,
            policy_s: 0.0,
            held_frames: 0,
        }
    }
}

/// What an evaluation was asked to do: the part of its summary that its
/// episodes' results do not give.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunHead {
    /// The task.
    pub task: String,
    /// The policy address.
    pub policy: String,
    /// Episodes asked for.
    pub episodes_requested: u64,
    /// Actions executed per observation.
    pub replan: usize,
    /// The frame limit of an episode.
    pub max_frames: usize,
    /// The protocol followed.
    pub protocol: super::Protocol,
    /// The images the policy was shown: none (`null`) without cameras.
    /// Summaries written before the choice existed say `rendered`, and so
    /// do earlier builds' summaries of runs without cameras.
    #[serde(default = "rendered_before_the_choice")]
    pub images: Option<super::images::ObservationImages>,
    /// How the images were drawn: none without cameras, and not recorded
    /// by summaries written before the choice existed (they were flat).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub renderer: Option<crate::render::RendererKind>,
    /// `[i, n]` when the run made only episodes e with e mod n = i (`eval
    /// --shard i/n`); absent for a whole run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<[u64; 2]>,
}

/// What a summary written before the choice of images existed showed.
fn rendered_before_the_choice() -> Option<super::images::ObservationImages> {
    Some(super::images::ObservationImages::Rendered)
}

/// The run's summary (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// What the run was asked to do.
    #[serde(flatten)]
    pub head: RunHead,
    /// Episodes that ended (the rest were not run: `stopped`).
    pub episodes: u64,
    /// Successful episodes.
    pub successes: u64,
    /// successes / episodes.
    pub success_rate: f64,
    /// The 95% Wilson score interval of the success rate.
    pub wilson_95: [f64; 2],
    /// The success rate under each of the task's rules (the deciding one gives `success_rate`).
    pub success_by_rule: std::collections::BTreeMap<String, f64>,
    /// Episodes that failed because of the policy or its server.
    pub policy_failures: u64,
    /// Frames executed in all.
    pub frames: u64,
    /// Wall time of the run in seconds.
    pub wall_s: f64,
    /// Executed frames per wall-clock second.
    pub frames_per_second: f64,
    /// Why the run stopped before all episodes, if it did.
    pub stopped: Option<String>,
}

impl Summary {
    /// The summary of the run `head` asked for, from its episodes'
    /// `results`, its wall time and why it stopped early (if it did).
    pub fn of(
        head: RunHead,
        results: &[EpisodeResult],
        wall_s: f64,
        stopped: Option<String>,
    ) -> Self {
        let episodes = results.len() as u64;
        let successes = results.iter().filter(|r| r.success).count() as u64;
        let frames: u64 = results.iter().map(|r| r.frames as u64).sum();
        Self {
            head,
            episodes,
            successes,
            success_rate: match episodes {
                0 => 0.0,
                n => successes as f64 / n as f64,
            },
            wilson_95: wilson_95(successes, episodes),
            success_by_rule: rates_by_rule(results.iter().map(|r| &r.outcome)),
            policy_failures: results.iter().filter(|r| r.policy_fault).count() as u64,
            frames,
            wall_s,
            frames_per_second: match wall_s > 0.0 {
                true => frames as f64 / wall_s,
                false => 0.0,
            },
            stopped,
        }
    }
}

/// The 95% Wilson score interval for `successes` of `n` trials ([0, 1] for none).
pub fn wilson_95(successes: u64, n: u64) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    const Z: f64 = 1.959_963_984_540_054;
    let n_f = n as f64;
    let p = successes as f64 / n_f;
    let z2 = Z * Z;
    let denominator = 1.0 + z2 / n_f;
    let centre = (p + z2 / (2.0 * n_f)) / denominator;
    let half = Z * (p * (1.0 - p) / n_f + z2 / (4.0 * n_f * n_f)).sqrt() / denominator;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

#[cfg(test)]
mod tests {
    use super::wilson_95;

    #[test]
    fn wilson_matches_known_values() {
        // 8 of 10: the textbook interval is [0.490, 0.943].
        let [lo, hi] = wilson_95(8, 10);
        assert!(
            (lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3,
            "{lo} {hi}"
        );
        // All of 5: the upper end is 1, the lower 0.566.
        let [lo, hi] = wilson_95(5, 5);
        assert!((lo - 0.5655).abs() < 1e-3 && hi == 1.0, "{lo} {hi}");
        assert_eq!(wilson_95(0, 0), [0.0, 1.0]);
    }
}
