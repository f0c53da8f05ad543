//! `deformgen/<run>/control`: request-response with a running host. Both
//! payloads are `[u8]` holding one JSON document: a [`ControlRequest`] and
//! its [`ControlReply`].

use serde::{Deserialize, Serialize};

/// Bytes the host accepts in one request.
pub const MAX_REQUEST_BYTES: usize = 64 * 1024;

/// What a client asks the host.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "command", rename_all = "kebab-case")]
pub enum ControlRequest {
    /// The host's task, run name, plugins and jobs.
    Status,
    /// The loaded plugins.
    ListPlugins,
    /// Load a plugin library under a name (the plugin's own when `None`).
    Load {
        /// A library path, or the name of a bundled plugin.
        library: String,
        /// The name to register it under.
        name: Option<String>,
    },
    /// Replace the library registered under `name`; the next job uses it.
    Swap {
        /// The registered name.
        name: String,
        /// The new library path, or a bundled plugin's name.
        library: String,
    },
    /// Start a job; the reply gives its id, `status` its progress.
    Run(Job),
    /// Finish the queued jobs, then stop the host (new requests go unanswered).
    Shutdown,
}

/// A job the host runs with its current plugins, one at a time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "job", rename_all = "kebab-case")]
pub enum Job {
    /// Perturb the task's demo's initial state with a registered strategy plugin.
    Perturb {
        /// The registered plugin name.
        plugin: String,
        /// States 0..states.
        states: u64,
        /// Output folder (on the host's machine).
        out: String,
        /// Seed of state 0; the task's when `None`.
        seed: Option<u64>,
        /// Parallel workers.
        workers: usize,
    },
    /// Replay the task's demo, publishing every frame on the particle stream.
    Replay {
        /// Frames to replay; all of the demo's when `None`.
        frames: Option<usize>,
    },
}

/// A loaded plugin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PluginEntry {
    /// The registered name.
    pub name: String,
    /// `perturb` or `warp`.
    pub kind: String,
    /// The plugin's own name.
    pub plugin: String,
    /// The plugin's version.
    pub version: String,
    /// The library followed.
    pub library: String,
}

/// Where a job is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "state", rename_all = "kebab-case")]
pub enum JobState {
    /// Waiting or running.
    Running,
    /// Finished; `summary` says what it did.
    Done {
        /// The job's own summary.
        summary: serde_json::Value,
    },
    /// Stopped with an error.
    Failed {
        /// Why.
        error: String,
    },
}

/// One job the host has been given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JobEntry {
    /// Its id (1, 2, ...).
    pub id: u64,
    /// What was asked.
    pub job: Job,
    /// Where it is.
    #[serde(flatten)]
    pub state: JobState,
}

/// What the host answers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "kebab-case")]
pub enum ControlReply {
    /// The host's status.
    Status {
        /// The task served.
        task: String,
        /// The run name in the service names.
        run: String,
        /// Loaded plugins.
        plugins: Vec<PluginEntry>,
        /// Jobs, oldest first.
        jobs: Vec<JobEntry>,
    },
    /// The loaded plugins.
    Plugins {
        /// In name order.
        plugins: Vec<PluginEntry>,
    },
    /// A plugin was loaded or swapped in.
    Loaded {
        /// The entry now registered.
        plugin: PluginEntry,
        /// The version it replaced, for a swap.
        replaced: Option<String>,
    },
    /// The host stops once its queued jobs end.
    ShuttingDown,
    /// A job was queued.
    Started {
        /// Its id.
        id: u64,
    },
    /// The request was refused.
    Error {
        /// Why, for the user.
        message: String,
    },
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_are_tagged_json() {
        let r = ControlRequest::Swap {
            name: "probe".into(),
            library: "/x.so".into(),
        };
        let text = serde_json::to_string(&r).unwrap();
        assert_eq!(
            text,
            r#"{"command":"swap","name":"probe","library":"/x.so"}"#
        );
        assert_eq!(serde_json::from_str::<ControlRequest>(&text).unwrap(), r);
        let job = ControlRequest::Run(Job::Replay { frames: Some(3) });
        let text = serde_json::to_string(&job).unwrap();
        assert_eq!(text, r#"{"command":"run","job":"replay","frames":3}"#);
    }
}
