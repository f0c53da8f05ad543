//! The pipeline's progress rendered on standard error: a bar with an ETA
//! per stage, and its notes printed above the bar.

use std::collections::HashMap;
use std::sync::{Mutex, PoisonError};

use indicatif::ProgressBar;

use crate::pipeline::progress::Progress;

/// A bar over `jobs` `unit` named `prefix`; hidden when `show` is false.
pub fn stage_bar(prefix: &str, unit: &str, jobs: u64, show: bool) -> ProgressBar {
    if !show {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(jobs);
    bar.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{prefix}} [{{bar:30}}] {{pos}}/{{len}} {unit}, {{elapsed}} elapsed, ETA {{eta}}"
        ))
        .expect("the template is valid")
        .progress_chars("=> "),
    );
    bar.set_prefix(prefix.to_string());
    bar
}

/// The bars of the stages under way. Notes are printed whether or not
/// bars are shown.
pub struct StageBars {
    show: bool,
    bars: Mutex<HashMap<String, ProgressBar>>,
}

impl StageBars {
    /// Bars drawn when `show` is true.
    pub fn new(show: bool) -> Self {
        Self {
            show,
            bars: Mutex::new(HashMap::new()),
        }
    }

    /// Draws what `event` changes.
    pub fn render(&self, event: Progress) {
        let mut bars = self.bars.lock().unwrap_or_else(PoisonError::into_inner);
        match event {
            Progress::Started { stage, unit, total } => {
                let bar = stage_bar(&stage, unit, total, self.show);
                bars.insert(stage, bar);
            }
            Progress::Begun { .. } | Progress::Judged { .. } => {}
            Progress::Advanced { stage } => {
                if let Some(bar) = bars.get(&stage) {
                    bar.inc(1);
                }
            }
            Progress::Note { text } => match bars.values().next() {
                Some(bar) => bar.suspend(|| eprintln!("{text}")),
                None => eprintln!("{text}"),
            },
            Progress::Finished { stage } => {
                if let Some(bar) = bars.remove(&stage) {
                    bar.finish_and_clear();
                }
            }
        }
    }
}

impl Drop for StageBars {
    /// A stage an error ended leaves no bar behind.
    fn drop(&mut self) {
        let bars = self.bars.get_mut().unwrap_or_else(PoisonError::into_inner);
        for (_, bar) in bars.drain() {
            bar.finish_and_clear();
        }
    }
}
