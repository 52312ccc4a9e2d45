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
/// Interrupted by a signal: 128 + its number (SIGHUP 1, SIGINT 2, SIGQUIT 3, SIGUSR1 10,
/// SIGTERM 15).
pub const INTERRUPTED_HUP: u8 = 129;
pub const INTERRUPTED_INT: u8 = 130;
pub const INTERRUPTED_QUIT: u8 = 131;
pub const INTERRUPTED_USR1: u8 = 138;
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
    eprintln!("error: {}", one_line(e));
    ExitCode::from(if is_bad_input(e) { BAD_INPUT } else { FAILED })
}

/// The error's chain on one line, each cause once (an error that shows its source in its
/// own text is not followed by that source again), with the user's folder named where a
/// cause names the staging folder beside it.
fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for c in e.chain() {
        let text = c.to_string();
        if !parts.last().is_some_and(|p| p.ends_with(&text)) {
            parts.push(text);
        }
    }
    user_paths(&parts.join(": "))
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
