//! A server process the benchmarks start and stop: spawned, its first
//! line of standard output read as the sign that it serves, killed when
//! dropped.

use std::io::BufRead as _;
use std::process::{Child, Command, Stdio};

use crate::error::chain;

/// A spawned server, killed when dropped.
pub struct Spawned(Child);

impl Drop for Spawned {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// Starts `command` and reads its first line, which must start with
/// `ready`; gives the server and the rest of that line. `what` names the
/// command and what to do about it in the error.
pub fn spawn_ready(
    mut command: Command,
    ready: &str,
    what: &str,
) -> Result<(Spawned, String), String> {
    let mut child = command
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start {what}: {e}"))?;
    let stdout = child.stdout.take().ok_or("no stdout")?;
    let server = Spawned(child);
    let mut line = String::new();
    std::io::BufReader::new(stdout)
        .read_line(&mut line)
        .map_err(|e| chain(&e))?;
    match line.trim().strip_prefix(ready) {
        Some(rest) => Ok((server, rest.trim().to_string())),
        None => Err(format!("{what} did not start (it said '{}')", line.trim())),
    }
}
