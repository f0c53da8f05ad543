//! How the pipeline tells of its progress: events that its caller renders
//! (the CLI as progress bars on standard error) or ignores.

use serde::Serialize;

/// One thing a stage of the pipeline reports (`--progress-json` prints it
/// as `{"event": "advanced", "stage": ...}`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum Progress {
    /// `stage` starts with `total` items of `unit` to do.
    Started {
        /// The stage's name (the strategy's, `warp`, `replay`).
        stage: String,
        /// What it counts.
        unit: &'static str,
        /// How many it will do.
        total: u64,
    },
    /// A worker of `stage` begins item `item` (a state's index), before it
    /// asks for the plugin of that job.
    Begun {
        /// The stage's name.
        stage: String,
        /// The item.
        item: u64,
    },
    /// One more item of `stage` is done.
    Advanced {
        /// The stage's name.
        stage: String,
    },
    /// An episode was recorded (or, in `eval`, run) and judged.
    Judged {
        /// Whether the task's deciding rule passed.
        success: bool,
    },
    /// Something a user should read, that does not stop the stage (a
    /// plugin swapped, a state that failed).
    Note {
        /// The message.
        text: String,
    },
    /// `stage` is over.
    Finished {
        /// The stage's name.
        stage: String,
    },
}

impl Progress {
    /// A note of `text`.
    pub fn note(text: impl Into<String>) -> Self {
        Self::Note { text: text.into() }
    }
}

/// Where the pipeline sends its progress; called from its worker threads.
pub type ProgressSink<'a> = &'a (dyn Fn(Progress) + Sync);

/// A sink for runs nobody watches.
pub fn ignore(_: Progress) {}
