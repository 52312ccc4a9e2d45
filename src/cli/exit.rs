//! The exit codes of `preselect`, in one table (README lists it), and which errors are the
//! user's input rather than a failure of the run.

use preselect::error::{Classified, Opt, OptionError};
use preselect::experiment::RunError;
use preselect::generate::GenerateError;
use preselect::io::StagingError;
use preselect::nn::{DataError, NnError};
use preselect::sampling::{SamplingError, ThreadsError};
use preselect::scenario::ScenarioError;
use preselect::solve::SolveError;
use preselect::viewer::ViewerError;
use std::process::ExitCode;

/// How `preselect` ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum Exit {
    Done = 0,
    /// The run failed while working (a GPU, a full disk, a training that diverged).
    Failed = 1,
    /// Bad input: an option, a scenario, a data or network file, an output folder; nothing
    /// was done.
    BadInput = 2,
    /// `generate --require-full` left tiles short of rows.
    ShortTiles = 3,
    /// Interrupted by a signal: 128 + its number (SIGHUP 1, SIGINT 2, SIGQUIT 3, SIGUSR1
    /// 10, SIGTERM 15).
    Hup = 129,
    Int = 130,
    Quit = 131,
    Usr1 = 138,
    Term = 143,
}

impl Exit {
    pub fn code(self) -> u8 {
        self as u8
    }
}

impl From<Exit> for ExitCode {
    fn from(e: Exit) -> Self {
        ExitCode::from(e.code())
    }
}

/// Bad input found by the binary's own checks.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

pub fn bad<T>(message: impl Into<String>) -> anyhow::Result<T> {
    Err(BadInput(message.into()).into())
}

/// The command line's name for an option the library checked.
pub fn flag(o: Opt) -> &'static str {
    match o {
        Opt::Threads => "--threads",
        Opt::Runs => "--runs",
        Opt::Hidden => "--hidden",
        Opt::Epochs => "--epochs",
        Opt::PositionEpochs => "--position-epochs",
        Opt::PositionWeight => "--position-weight",
        Opt::ClearanceWeight => "--clearance-weight",
        Opt::ClearanceMargin => "--clearance-margin",
        Opt::Methods => "--methods",
        Opt::Validation => "--validation",
        Opt::AreaTargets => "--area-targets",
        Opt::NearPath => "--near-path",
        Opt::OutFolder | Opt::OutFile => "--out",
        Opt::Path => "--path",
        Opt::Seconds => "--seconds",
        Opt::Repeats => "--repeats",
    }
}

/// An option the library refused, in the command line's words (`--runs 0: ...`).
pub fn spelled(e: &OptionError) -> String {
    e.spelled(flag(e.option), " ")
}

/// The option a cause of the chain names, where the library's error type says it is one.
fn option_of(c: &(dyn std::error::Error + 'static)) -> Option<OptionError> {
    fn of<E: Classified + std::error::Error + 'static>(
        c: &(dyn std::error::Error + 'static),
    ) -> Option<OptionError> {
        c.downcast_ref::<E>().and_then(Classified::option)
    }
    of::<OptionError>(c)
        .or_else(|| of::<RunError>(c))
        .or_else(|| of::<NnError>(c))
        .or_else(|| of::<SolveError>(c))
        .or_else(|| of::<StagingError>(c))
        .or_else(|| of::<ViewerError>(c))
        .or_else(|| of::<SamplingError>(c))
        .or_else(|| of::<ThreadsError>(c))
}

/// Some cause in the chain is bad input, as the binary's own checks or the library's error
/// types ([`Classified`]) say.
fn is_bad_input(e: &anyhow::Error) -> bool {
    fn says<E: Classified + std::error::Error + 'static>(
        c: &(dyn std::error::Error + 'static),
    ) -> bool {
        c.downcast_ref::<E>().is_some_and(Classified::is_bad_input)
    }
    e.chain().any(|c| {
        c.is::<BadInput>()
            || says::<ScenarioError>(c)
            || says::<DataError>(c)
            || says::<NnError>(c)
            || says::<StagingError>(c)
            || says::<ViewerError>(c)
            || says::<SolveError>(c)
            || says::<SamplingError>(c)
            || says::<OptionError>(c)
            || says::<RunError>(c)
    })
}

/// Prints the error's chain on one line and picks its code; a closed stdout is no error.
pub fn report(e: &anyhow::Error) -> ExitCode {
    let broken_pipe = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    });
    if broken_pipe {
        return Exit::Done.into();
    }
    eprintln!("error: {}", one_line(e));
    if is_bad_input(e) {
        Exit::BadInput.into()
    } else {
        Exit::Failed.into()
    }
}

/// The error's chain on one line, each cause once (an error that shows its source in its
/// own text is not followed by that source again), with the user's folder named where a
/// cause names the staging folder beside it.
fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in e.chain() {
        let text = option_of(c).map_or_else(|| in_cli_words(c), |o| spelled(&o));
        if !parts.last().is_some_and(|p| p.ends_with(&text)) {
            parts.push(text);
        }
    }
    user_paths(&parts.join(": "))
}

/// A cause as the command line says it: a failed GPU names the flag that avoids it.
fn in_cli_words(c: &(dyn std::error::Error + 'static)) -> String {
    match gpu_failure(c) {
        Some(why) => format!("GPU sampling failed: {why} (rerun with --backend cpu)"),
        None => c.to_string(),
    }
}

/// Why the GPU failed, where the cause is that (itself, or inside the stages' transparent
/// errors, which the chain does not list).
fn gpu_failure<'a>(c: &'a (dyn std::error::Error + 'static)) -> Option<&'a str> {
    let sampling =
        c.downcast_ref::<SamplingError>()
            .or_else(|| match c.downcast_ref::<GenerateError>() {
                Some(GenerateError::Sampling(s)) => Some(s),
                _ => match c.downcast_ref::<RunError>() {
                    Some(RunError::Generate(GenerateError::Sampling(s))) => Some(s),
                    _ => None,
                },
            });
    match sampling? {
        SamplingError::Gpu(why) => Some(why),
        SamplingError::Threads(_) => None,
    }
}

/// `DIR/.NAME.preselect-staging-PID/FILE` as `DIR/NAME/FILE`: where the file will be.
fn user_paths(text: &str) -> String {
    const MARK: &str = ".preselect-staging-";
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(i) = rest.find(MARK) {
        let head = &rest[..i];
        // The hidden folder's name starts after the last separator before the mark.
        let start = head.rfind(['/', ' ']).map_or(0, |k| k + 1);
        let digits = rest[i + MARK.len()..]
            .find(|c: char| !c.is_ascii_digit())
            .unwrap_or(rest.len() - i - MARK.len());
        match head[start..].strip_prefix('.') {
            Some(name) if digits > 0 => {
                out.push_str(&head[..start]);
                out.push_str(name);
            }
            _ => out.push_str(&rest[..i + MARK.len() + digits]),
        }
        rest = &rest[i + MARK.len() + digits..];
    }
    out.push_str(rest);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each error type's own word decides the code, wherever it sits in the chain.
    #[test]
    fn each_error_type_says_whether_it_is_bad_input() {
        let failed = NnError::Diverged {
            method: preselect::nn::Method::Br,
            epochs: 3,
            file: "d.csv".into(),
        };
        let bad = NnError::OutputsMismatch {
            net: 7,
            links: 6,
            scenario: "s".into(),
        };
        let cases: Vec<(anyhow::Error, bool)> = vec![
            (anyhow::Error::new(failed).context("training"), false),
            (anyhow::Error::new(bad).context("eval"), true),
            (anyhow::Error::new(ScenarioError::Toml("x".into())), true),
            (
                anyhow::Error::new(ViewerError::Write {
                    file: "f".into(),
                    reason: "full".into(),
                }),
                false,
            ),
            (anyhow::Error::new(ViewerError::Data("rows".into())), true),
            (anyhow::Error::new(SolveError::Input("--path".into())), true),
            (anyhow::Error::new(BadInput("--runs 0".into())), true),
            (anyhow::Error::new(std::io::Error::other("disk")), false),
        ];
        for (e, want) in cases {
            assert_eq!(is_bad_input(&e), want, "{e:#}");
        }
        assert_eq!(Exit::BadInput.code(), 2);
        assert_eq!(Exit::Int.code(), 128 + 2);
        assert_eq!(Exit::Term.code(), 128 + 15);
    }

    /// The library says the CPU needs no GPU; the command line names its flag, wherever
    /// the failure sits.
    #[test]
    fn a_failed_gpu_names_the_flag() {
        let gpu = || SamplingError::Gpu("no adapter".into());
        for e in [
            anyhow::Error::new(gpu()),
            anyhow::Error::new(GenerateError::from(gpu())),
            anyhow::Error::new(RunError::from(GenerateError::from(gpu()))).context("run"),
        ] {
            let line = one_line(&e);
            assert!(
                line.ends_with("GPU sampling failed: no adapter (rerun with --backend cpu)"),
                "{line}"
            );
        }
    }

    #[test]
    fn a_full_disk_names_the_users_folder_and_its_cause_once() {
        let io = std::io::Error::from_raw_os_error(28);
        let e = anyhow::Error::new(io).context(format!(
            "writing small/.r.preselect-staging-17899/training.csv: {}",
            std::io::Error::from_raw_os_error(28)
        ));
        let line = one_line(&e);
        assert_eq!(
            line,
            "writing small/r/training.csv: No space left on device (os error 28)"
        );
        assert_eq!(
            user_paths("a .x.preselect-staging-"),
            "a .x.preselect-staging-"
        );
    }
}
