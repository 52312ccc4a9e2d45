//! Which errors are the user's input rather than a failure of the work: each error type of
//! the library says so itself, and the binary turns that into its exit code (2 or 1).

/// An error that knows whether it is bad input (nothing was done, the input must change)
/// or a failure while working (a GPU, a full disk, a training that diverged).
pub trait Classified {
    fn is_bad_input(&self) -> bool;

    /// Where the fault is an option's value: the option, for each front end to name in its
    /// own spelling (`--threads 99` on the command line, `threads=99` in Python).
    fn option(&self) -> Option<OptionError> {
        None
    }
}

/// The options the library checks, by meaning; the CLI and the Python package each map them
/// to their own names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Opt {
    Threads,
    Runs,
    Hidden,
    Epochs,
    PositionEpochs,
    PositionWeight,
    ClearanceWeight,
    ClearanceMargin,
    Methods,
    Validation,
    AreaTargets,
    NearPath,
    OutFolder,
    OutFile,
    Path,
    Seconds,
    Repeats,
}

impl Opt {
    /// The option in words, for a message with no front end's spelling.
    pub fn meaning(self) -> &'static str {
        match self {
            Opt::Threads => "the thread count",
            Opt::Runs => "the number of runs",
            Opt::Hidden => "the number of hidden neurons",
            Opt::Epochs => "the epoch limit",
            Opt::PositionEpochs => "the end-point stage's epoch limit",
            Opt::PositionWeight => "the end-point weight",
            Opt::ClearanceWeight => "the clearance weight",
            Opt::ClearanceMargin => "the clearance margin",
            Opt::Methods => "the training methods",
            Opt::Validation => "the validation division",
            Opt::AreaTargets => "the number of area targets",
            Opt::NearPath => "the fine-tuning band round the path",
            Opt::OutFolder => "the output folder",
            Opt::OutFile => "the output file",
            Opt::Path => "the path",
            Opt::Seconds => "the seconds of each measurement",
            Opt::Repeats => "the number of repeats",
        }
    }
}

/// An option refused before any work: which, its value as given (empty where the option
/// is a switch or a list judged whole), and the rule it breaks.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}", self.spelled(self.option.meaning(), " "))]
pub struct OptionError {
    pub option: Opt,
    pub value: String,
    pub rule: String,
}

impl OptionError {
    pub fn new(option: Opt, value: impl std::fmt::Display, rule: impl Into<String>) -> Self {
        Self {
            option,
            value: value.to_string(),
            rule: rule.into(),
        }
    }

    /// The message with the option called `name`, its value after `joint` (`" "` for
    /// `--runs 0`, `"="` for `runs=0`).
    pub fn spelled(&self, name: &str, joint: &str) -> String {
        if self.value.is_empty() {
            format!("{name}: {}", self.rule)
        } else {
            format!("{name}{joint}{}: {}", self.value, self.rule)
        }
    }

    /// At least 1.
    pub fn at_least_one(option: Opt, v: usize) -> Result<(), Self> {
        if v == 0 {
            return Err(Self::new(option, 0, "must be at least 1"));
        }
        Ok(())
    }
}

impl Classified for OptionError {
    fn is_bad_input(&self) -> bool {
        true
    }

    fn option(&self) -> Option<OptionError> {
        Some(self.clone())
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
