//! Signals that end a run (SIGINT, SIGTERM, SIGHUP of a closed terminal, SIGQUIT, SIGUSR1):
//! a command writes into a staging folder that is swapped in only at the end, so on a
//! signal the handler removes the staging folders still open, says so in one line and exits
//! 128 + the signal's number: the output folder stays as it was. A swap in progress finishes
//! first (it holds the same lock); a signal that arrives once the output is complete says
//! so and exits 0, since the folder then holds the new output.

use super::exit::Exit;
use preselect::io::{Staging, StagingError};
use signal_hook::consts::{SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGUSR1};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Staging folders of this process not yet swapped in.
static OPEN: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Output folders this process has swapped in (under `OPEN`'s lock).
static DONE_FOLDERS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

const SIGNALS: [(i32, &str, Exit); 5] = [
    (SIGINT, "SIGINT", Exit::Int),
    (SIGTERM, "SIGTERM", Exit::Term),
    (SIGHUP, "SIGHUP", Exit::Hup),
    (SIGQUIT, "SIGQUIT", Exit::Quit),
    (SIGUSR1, "SIGUSR1", Exit::Usr1),
];

pub fn install() {
    let Ok(mut signals) = signal_hook::iterator::Signals::new(SIGNALS.map(|s| s.0)) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
            for dir in open.iter() {
                for _ in 0..5 {
                    if std::fs::remove_dir_all(dir).is_ok() || !dir.exists() {
                        break;
                    }
                }
            }
            let (_, name, code) =
                SIGNALS
                    .into_iter()
                    .find(|s| s.0 == sig)
                    .unwrap_or((sig, "a signal", Exit::Term));
            let done = DONE_FOLDERS.lock().unwrap_or_else(|p| p.into_inner());
            if open.is_empty()
                && let Some(dir) = done.last()
            {
                eprintln!(
                    "preselect: interrupted ({name}) after the output was complete: {} holds the new output",
                    dir.display()
                );
                std::process::exit(Exit::Done.code() as i32);
            }
            eprintln!("preselect: interrupted ({name}); the output folder is as it was");
            std::process::exit(code.code() as i32);
        }
    });
}

/// A staging folder the signal handler knows about; dropped uncommitted, it is removed.
pub struct Output {
    staging: Option<Staging>,
}

impl Output {
    /// Locks `target` and opens its staging folder.
    pub fn begin(target: &Path) -> Result<Self, StagingError> {
        let mut open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
        let staging = Staging::begin(target)?;
        open.push(staging.dir().to_path_buf());
        Ok(Self {
            staging: Some(staging),
        })
    }

    /// Where the command writes.
    pub fn dir(&self) -> &Path {
        self.staging.as_ref().expect("open until committed").dir()
    }

    /// Swaps the staging folder in as a whole, out of the signal handler's way.
    pub fn commit(self) -> std::io::Result<()> {
        self.finish(|s| s.commit())
    }

    /// Moves the staging folder's files into the target, out of the signal handler's way,
    /// removing the target's files `stale` names.
    pub fn commit_merge(self, stale: &dyn Fn(&str) -> bool) -> std::io::Result<()> {
        self.finish(|s| s.commit_merge(stale))
    }

    fn finish(
        mut self,
        commit: impl FnOnce(Staging) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        pause_at("commit");
        let mut open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
        let staging = self.staging.take().expect("open until committed");
        let dir = staging.dir().to_path_buf();
        let target = staging.target().to_path_buf();
        open.retain(|d| *d != dir);
        commit(staging)?;
        DONE_FOLDERS
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .push(target);
        // Still under the lock: a signal now waits, then finds the output complete.
        pause_at("swapped");
        Ok(())
    }
}

impl Drop for Output {
    fn drop(&mut self) {
        if let Some(s) = self.staging.take() {
            let mut open = OPEN.lock().unwrap_or_else(|p| p.into_inner());
            open.retain(|d| d != s.dir());
            drop(s);
        }
    }
}

/// Holds the process (for tests) where `PRESELECT_PAUSE_AT` names `stage`, for
/// `PRESELECT_PAUSE_S` seconds (default 60).
pub fn pause_at(stage: &str) {
    if std::env::var("PRESELECT_PAUSE_AT").is_ok_and(|s| s == stage) {
        eprintln!("paused at {stage}");
        let secs = std::env::var("PRESELECT_PAUSE_S")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(60);
        std::thread::sleep(std::time::Duration::from_secs(secs));
    }
}
