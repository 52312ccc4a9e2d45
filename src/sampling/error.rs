//! What sampling refuses or fails with: a thread count beyond the cap (bad input, whichever
//! front end asked) and a GPU that fails (the work's).

use crate::error::{Classified, Opt, OptionError};

#[derive(Debug, PartialEq, thiserror::Error)]
pub enum SamplingError {
    #[error("GPU sampling failed: {0} (the CPU backend needs no GPU)")]
    Gpu(String),
    /// Refused before any thread starts, whichever front end asked.
    #[error(transparent)]
    Threads(#[from] ThreadsError),
}

/// At most this many sampler threads per core: beyond it threads only wait for each other
/// (and thousands of them took minutes to start).
pub const THREADS_PER_CORE: usize = 4;

/// A thread count beyond [`THREADS_PER_CORE`] per core of this machine.
#[derive(Debug, PartialEq)]
pub struct ThreadsError {
    pub asked: usize,
    pub cores: usize,
}

impl std::fmt::Display for ThreadsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the thread count {}: {}", self.asked, self.rule())
    }
}

impl std::error::Error for ThreadsError {}

impl ThreadsError {
    /// The limit, after the value: each front end puts its own name for the option first.
    pub fn rule(&self) -> String {
        format!(
            "at most {} ({THREADS_PER_CORE} per core on this machine's {}); 0 uses one per core",
            THREADS_PER_CORE * self.cores,
            self.cores
        )
    }
}

/// `threads` (0: one per core) if it is at most [`THREADS_PER_CORE`] per core, checked
/// before any thread starts.
pub fn check_threads(threads: usize) -> Result<usize, ThreadsError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if threads > THREADS_PER_CORE * cores {
        return Err(ThreadsError {
            asked: threads,
            cores,
        });
    }
    Ok(threads)
}

impl Classified for SamplingError {
    /// A thread count beyond the cap is the user's; a GPU that fails is the work's.
    fn is_bad_input(&self) -> bool {
        matches!(self, SamplingError::Threads(_))
    }

    fn option(&self) -> Option<OptionError> {
        match self {
            SamplingError::Threads(e) => e.option(),
            SamplingError::Gpu(_) => None,
        }
    }
}

impl Classified for ThreadsError {
    /// A thread count beyond the cap, refused before any thread starts.
    fn is_bad_input(&self) -> bool {
        true
    }

    fn option(&self) -> Option<OptionError> {
        Some(OptionError::from(self))
    }
}

impl From<&ThreadsError> for OptionError {
    fn from(e: &ThreadsError) -> Self {
        OptionError::new(Opt::Threads, e.asked, e.rule())
    }
}
