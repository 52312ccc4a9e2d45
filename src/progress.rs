//! What long stages report while they work. The library calls it and prints nothing; the
//! binary draws progress bars on stderr; tests, benches and `--quiet` pass [`Silent`].

/// One bar at a time: `start`, `advance` as work is done, `finish`; `note` for a line worth
/// showing between bars (a stage heading, a result, a warning).
pub trait Progress: Sync {
    /// A stage of `len` units (`unit`: "samples", "epochs") begins, called `what`.
    fn start(&self, _what: &str, _unit: &str, _len: u64) {}
    /// `done` units of the current stage, and a short message.
    fn advance(&self, _done: u64, _message: &str) {}
    fn finish(&self) {}
    fn note(&self, _line: &str) {}
}

/// Reports nothing.
pub struct Silent;

impl Progress for Silent {}
