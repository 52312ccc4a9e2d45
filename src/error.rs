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

impl Classified for crate::sampling::SamplingError {
    /// A thread count beyond the cap is the user's; a GPU that fails is the work's.
    fn is_bad_input(&self) -> bool {
        matches!(self, crate::sampling::SamplingError::Threads(_))
    }
}

impl Classified for crate::sampling::ThreadsError {
    /// A thread count beyond the cap, refused before any thread starts.
    fn is_bad_input(&self) -> bool {
        true
    }
}

/// A number as messages print it: plainly where that is short, with an exponent for very
/// large or tiny magnitudes (`1e300`, not the 301 digits `{}` writes for an f64).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Num;

    #[test]
    fn numbers_print_short() {
        let s = |v: f64| Num(v).to_string();
        assert_eq!(s(1e300), "1e300");
        assert_eq!(s(-1e300), "-1e300");
        assert_eq!(s(1e-300), "1e-300");
        assert_eq!(s(2.5e16), "2.5e16");
        assert_eq!(s(1234.5), "1234.5");
        assert_eq!(s(0.001), "0.001");
        assert_eq!(s(0.0), "0");
        assert_eq!(s(25.0), "25");
        assert_eq!(s(f64::NAN), "NaN");
        assert_eq!(s(f64::NEG_INFINITY), "-inf");
    }
}
