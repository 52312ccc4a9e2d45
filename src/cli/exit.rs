//! The exit codes of `preselect`, in one table (README lists it), and which errors are the
//! user's input rather than a failure of the run.

use preselect::io::StagingError;
use preselect::nn::{DataError, NnError};
use preselect::scenario::ScenarioError;
use preselect::viewer::ViewerError;
use std::process::ExitCode;

pub const DONE: u8 = 0;
/// The run failed while working (a GPU, a full disk, a training that diverged).
pub const FAILED: u8 = 1;
/// Bad input: an option, a scenario, a data or network file, an output folder; nothing was
/// done.
pub const BAD_INPUT: u8 = 2;
/// `generate --require-full` left tiles short of rows.
pub const SHORT_TILES: u8 = 3;
/// Interrupted by SIGINT (128 + 2) or SIGTERM (128 + 15).
pub const INTERRUPTED_INT: u8 = 130;
pub const INTERRUPTED_TERM: u8 = 143;

/// Bad input found by the binary's own checks.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

pub fn bad<T>(message: impl Into<String>) -> anyhow::Result<T> {
    Err(BadInput(message.into()).into())
}

fn is_bad_input(e: &anyhow::Error) -> bool {
    e.chain().any(|c| {
        c.is::<BadInput>()
            || c.is::<ScenarioError>()
            || c.is::<DataError>()
            || matches!(
                c.downcast_ref::<NnError>(),
                Some(e) if !matches!(e, NnError::Diverged { .. } | NnError::NonFiniteOutput { .. })
            )
            || c.is::<StagingError>()
            || c.downcast_ref::<ViewerError>()
                .is_some_and(ViewerError::is_bad_input)
    })
}

/// Prints the error's chain on one line and picks its code; a closed stdout is no error.
pub fn report(e: &anyhow::Error) -> ExitCode {
    let broken_pipe = e.chain().any(|c| {
        c.downcast_ref::<std::io::Error>()
            .is_some_and(|io| io.kind() == std::io::ErrorKind::BrokenPipe)
    });
    if broken_pipe {
        return ExitCode::from(DONE);
    }
    eprintln!("error: {e:#}");
    ExitCode::from(if is_bad_input(e) { BAD_INPUT } else { FAILED })
}
