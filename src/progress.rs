//! What long stages report while they work. The library calls it and prints nothing; the
//! binary draws progress bars on stderr; tests, benches and `--quiet` pass [`Silent`].

/// One bar at a time: `start`, `advance` as work is done, `finish`; `note` for a line worth
/// showing between bars (a stage heading, a result, a warning).
/// The stages of `preselect run`, in order: what a stage event names (the binary prints
/// its heading, tests hold the process at one by name).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    Generation,
    Training,
    Check,
    Readjustment,
    Figures,
}

impl Stage {
    pub const ALL: [Stage; 5] = [
        Stage::Generation,
        Stage::Training,
        Stage::Check,
        Stage::Readjustment,
        Stage::Figures,
    ];

    /// Its name (`PRESELECT_PAUSE_AT` takes it).
    pub fn name(self) -> &'static str {
        match self {
            Stage::Generation => "generation",
            Stage::Training => "training",
            Stage::Check => "check",
            Stage::Readjustment => "readjustment",
            Stage::Figures => "figures",
        }
    }

    /// 1-based place among [`Stage::ALL`].
    pub fn number(self) -> usize {
        Stage::ALL.iter().position(|s| *s == self).expect("listed") + 1
    }

    /// `[k/5] what`: the line a stage begins with.
    pub fn heading(self, what: &str) -> String {
        format!("[{}/{}] {what}", self.number(), Stage::ALL.len())
    }
}

pub trait Progress: Sync {
    /// `stage` of `run` begins, doing `what`.
    fn stage(&self, stage: Stage, what: &str) {
        self.note(&stage.heading(what));
    }
    /// A stage of `len` units (`unit`: "samples", "epochs") begins, called `what`.
    fn start(&self, _what: &str, _unit: &str, _len: u64) {}
    /// `done` units of the current stage, and a short message.
    fn advance(&self, _done: u64, _message: &str) {}
    fn finish(&self) {}
    fn note(&self, _line: &str) {}
    /// Whether the caller asked the work to stop (the Python package's Ctrl-C; the binary
    /// ends on a signal instead). Long loops look between rounds and epochs, within a
    /// fraction of a second, and return their `Cancelled` error; nothing is written after.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Err(`cancelled`) once the caller asked the work to stop ([`Progress::cancelled`]): what
/// each stage looks at between its rounds, epochs or steps, with its own error.
pub fn go_on<E>(progress: &dyn Progress, cancelled: E) -> Result<(), E> {
    if progress.cancelled() {
        Err(cancelled)
    } else {
        Ok(())
    }
}

/// Reports nothing.
pub struct Silent;

impl Progress for Silent {}
