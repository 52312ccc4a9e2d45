//! Which errors are the user's input rather than a failure of the work: each error type of
//! the library says so itself, and the binary turns that into its exit code (2 or 1).

/// An error that knows whether it is bad input (nothing was done, the input must change)
/// or a failure while working (a GPU, a full disk, a training that diverged).
pub trait Classified {
    fn is_bad_input(&self) -> bool;
}

impl Classified for crate::scenario::ScenarioError {
    /// A scenario that does not load or validate.
    fn is_bad_input(&self) -> bool {
        true
    }
}

impl Classified for crate::nn::DataError {
    /// A dataset that cannot be read or does not fit.
    fn is_bad_input(&self) -> bool {
        true
    }
}

impl Classified for crate::nn::NnError {
    /// All but a training that diverged and a network without a finite pose: those are
    /// the work failing on input that was good.
    fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            crate::nn::NnError::Diverged { .. }
                | crate::nn::NnError::NonFiniteOutput { .. }
                | crate::nn::NnError::Cancelled
        )
    }
}

impl Classified for crate::io::StagingError {
    /// An output folder that may not or cannot be used, found before any work.
    fn is_bad_input(&self) -> bool {
        true
    }
}

impl Classified for crate::io::BadFile {
    /// An output file that may not or cannot be written, found before any work.
    fn is_bad_input(&self) -> bool {
        true
    }
}

impl Classified for crate::viewer::ViewerError {
    /// Everything but a failed write is a problem of the run folder given.
    fn is_bad_input(&self) -> bool {
        !matches!(self, crate::viewer::ViewerError::Write { .. })
    }
}

impl Classified for crate::solve::SolveError {
    /// A run folder, a network or targets that do not serve; a network's own error as
    /// [`crate::nn::NnError`] says.
    fn is_bad_input(&self) -> bool {
        match self {
            crate::solve::SolveError::Nn(e) => e.is_bad_input(),
            _ => true,
        }
    }
}
