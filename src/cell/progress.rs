//! [`Progress`]: a progress bar for long runs.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::sim::{Observer, SimSample};

/// Shows a progress bar once a run has taken a second, on a terminal only.
pub struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: bool,
    enabled: bool,
    duration: f64,
}

impl Progress {
    /// A bar for a run of `duration` simulated seconds.
    pub fn new(duration: f64) -> Self {
        let bar = ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::hidden());
        if let Ok(style) = ProgressStyle::with_template(
            "{spinner} simulating [{bar:40}] {percent}% ({elapsed} elapsed, {eta} left)",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Self {
            bar,
            start: Instant::now(),
            shown: false,
            enabled: std::io::stderr().is_terminal(),
            duration,
        }
    }
}

impl Observer for Progress {
    fn observe(&mut self, s: &SimSample) {
        if !self.enabled {
            return;
        }
        if !self.shown && self.start.elapsed().as_secs_f64() > 1.0 {
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            self.shown = true;
        }
        if self.shown {
            self.bar
                .set_position((1000.0 * s.t / self.duration.max(1e-9)) as u64);
        }
    }
    fn finish(&mut self) {
        self.bar.finish_and_clear();
    }
}
