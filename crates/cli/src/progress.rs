//! Progress on stderr (indicatif spinner), silent with `-q` or when stderr is not a terminal.

use std::time::Duration;

use indicatif::{ProgressBar, ProgressStyle};

/// A spinner with the current step.
pub struct Progress {
    bar: Option<ProgressBar>,
}

impl Progress {
    /// A spinner unless `quiet`.
    pub fn new(quiet: bool, what: &str) -> Self {
        if quiet {
            return Self { bar: None };
        }
        let bar = ProgressBar::new_spinner();
        if let Ok(style) = ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            bar.set_style(style);
        }
        bar.set_message(what.to_string());
        bar.enable_steady_tick(Duration::from_millis(120));
        Self { bar: Some(bar) }
    }
    /// Shows the current step.
    pub fn set(&self, step: &str) {
        if let Some(b) = &self.bar {
            b.set_message(step.to_string());
        }
    }
    /// Removes the spinner.
    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}
