//! The progress bar on stderr: the library's [`Progress`] events drawn by indicatif, hidden
//! when stderr is not a terminal or with `--quiet`.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use meshless::progress::{Progress, ProgressSink};
use std::io::IsTerminal;

/// A progress bar that shows the current phase and, for loops, the step count.
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    /// A bar on stderr, hidden if `quiet` or stderr is not a terminal.
    pub fn new(quiet: bool) -> Self {
        let bar = ProgressBar::new(0);
        if quiet || !std::io::stderr().is_terminal() {
            bar.set_draw_target(ProgressDrawTarget::hidden());
        }
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {prefix} {pos}/{len} {msg}",
            )
            .expect("a valid template"),
        );
        Bar { bar }
    }
}

impl ProgressSink for Bar {
    fn report(&self, event: Progress<'_>) {
        match event {
            Progress::Phase(name) => self.bar.set_message(name.to_string()),
            Progress::Step { what, done, total } => {
                self.bar.set_prefix(what.to_string());
                self.bar.set_length(total as u64);
                self.bar.set_position(done as u64);
            }
            _ => {}
        }
        self.bar.tick();
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
