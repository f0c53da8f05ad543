//! Progress as JSON lines on standard output, for launchers that run
//! `deformgen` as a subprocess (`--progress-json`) and gather many runs'
//! progress into one bar.

use serde::Serialize;
use std::io::Write as _;

/// Prints `event` as one JSON line on standard output, flushed at once so
/// that a reader sees it as it happens.
pub fn print_json_line(event: &impl Serialize) {
    if let Ok(mut line) = serde_json::to_string(event) {
        line.push('\n');
        let mut out = std::io::stdout().lock();
        // A launcher that stopped reading does not stop the run.
        let _ = out.write_all(line.as_bytes()).and_then(|_| out.flush());
    }
}
