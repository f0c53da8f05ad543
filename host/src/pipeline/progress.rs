//! How the pipeline tells of its progress: events that its caller renders
//! (the CLI as progress bars on standard error) or ignores.

/// One thing a stage of the pipeline reports.
#[derive(Clone, Debug, PartialEq, Eq)]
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
    /// Something a user should read, that does not stop the stage (a
    /// plugin swapped, a state that failed).
    Note(String),
    /// `stage` is over.
    Finished {
        /// The stage's name.
        stage: String,
    },
}

/// Where the pipeline sends its progress; called from its worker threads.
pub type ProgressSink<'a> = &'a (dyn Fn(Progress) + Sync);

/// A sink for runs nobody watches.
pub fn ignore(_: Progress) {}
