//! Progress of long computations, reported through a callback so that the library never
//! prints: a front end turns the events into a progress bar (the CLI) or a log line.

/// One progress event.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Progress<'a> {
    /// A phase of a run starts (`cloud`, `mesh`, `shape functions`, `assembly`, `solve`,
    /// `errors`).
    Phase(&'a str),
    /// Step `done` of `total` of a loop (`what` names it: `run` of a sweep, `step` of a
    /// placement, `iteration` of a solver).
    Step {
        /// The loop.
        what: &'a str,
        /// Steps completed.
        done: usize,
        /// Steps in all (an upper bound for iterations that may stop early).
        total: usize,
    },
}

/// Receives [`Progress`] events; `Sync` so that parallel code may report.
pub trait ProgressSink: Sync {
    /// Handles one event.
    fn report(&self, event: Progress<'_>);
}

/// Ignores every event.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl ProgressSink for Silent {
    fn report(&self, _: Progress<'_>) {}
}

impl<F: Fn(Progress<'_>) + Sync> ProgressSink for F {
    fn report(&self, event: Progress<'_>) {
        self(event)
    }
}
