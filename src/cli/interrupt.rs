//! Signals that end a run (SIGINT, SIGTERM, SIGHUP of a closed terminal, SIGQUIT, SIGUSR1):
//! a command writes into a staging folder that is swapped in only at the end, or into one
//! file's temporary that is renamed into place only at the end, so on a signal the handler
//! removes the staging folders and temporaries still open, holds back every rename still to
//! come, says so in one line and exits 128 + the signal's number: the output folder stays as
//! it was, or nothing was written. A swap in progress finishes first (it holds the same
//! locks); a signal that arrives once the output is complete says so and exits 0, since the
//! output then is the new one.

use super::exit::Exit;
use preselect::io::{OutFile, Staging, StagingError};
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

/// What a command's output is, for the handler's last line.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Writes {
    /// An output folder, swapped in as a whole (`run`, `generate`, `train`).
    Folder,
    /// Single files (`solve`, `view`, `eval`), or nothing.
    Files,
}

pub fn install(writes: Writes) {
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
            // Held until the exit: no temporary is renamed into place after this.
            let files = preselect::io::abandon_temporaries();
            let (_, name, code) =
                SIGNALS
                    .into_iter()
                    .find(|s| s.0 == sig)
                    .unwrap_or((sig, "a signal", Exit::Term));
            let done = DONE_FOLDERS.lock().unwrap_or_else(|p| p.into_inner());
            let complete = match writes {
                Writes::Folder => done.last().filter(|_| open.is_empty()),
                // The command's file comes first; a manifest that lists it may follow.
                Writes::Files => files.written().first(),
            };
            if let Some(out) = complete {
                eprintln!(
                    "preselect: interrupted ({name}) after the output was complete: {} holds the new output",
                    out.display()
                );
                std::process::exit(Exit::Done.code() as i32);
            }
            let state = match writes {
                Writes::Folder => "the output folder is as it was",
                Writes::Files => "nothing was written",
            };
            eprintln!("preselect: interrupted ({name}); {state}");
            std::process::exit(code.code() as i32);
        }
    });
}

/// Writes one output file whole, through a temporary the handler knows about (or in place,
/// for a device or a FIFO).
pub fn write_file(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = OutFile::create(path)?;
    f.write_all(bytes)?;
    pause_at("write");
    f.finish()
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
