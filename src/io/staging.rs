//! The staging folder of one command's outputs. `begin` locks the target folder (an advisory
//! lock on a file beside it), clears what dead runs left, and makes a fresh folder beside the
//! target; the command writes there; `commit` swaps it in with two renames and removes the
//! previous folder, so the target is always either the previous complete output or the new
//! one, and files the new run does not write do not survive. Dropped uncommitted, the
//! staging folder is removed.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum StagingError {
    #[error("{dir} is being written by another preselect (pid {pid})")]
    Locked { dir: String, pid: String },
    #[error("cannot create output folder {dir}: {reason}")]
    CannotCreate { dir: String, reason: String },
    #[error("output folder {dir} is not writable: {reason}")]
    NotWritable { dir: String, reason: String },
    #[error(
        "{dir} holds files preselect did not write (no summary.json); it would be replaced as a whole: choose another --out or empty it"
    )]
    NotOurs { dir: String },
}

/// A folder a command may replace as a whole: missing, empty, or written by preselect (it
/// holds `summary.json`), so a mistyped `--out` never takes a user's folder with it.
pub fn check_replaceable(target: &Path) -> Result<(), StagingError> {
    let Ok(mut entries) = std::fs::read_dir(target) else {
        return Ok(());
    };
    if entries.next().is_none() || target.join("summary.json").exists() {
        return Ok(());
    }
    Err(StagingError::NotOurs {
        dir: target.display().to_string(),
    })
}

pub struct Staging {
    target: PathBuf,
    dir: PathBuf,
    /// Held for the command's life: the advisory lock.
    _lock: File,
    committed: bool,
}

/// `parent/.name.preselect-KIND[-pid]`: the hidden siblings of `target`.
fn sibling(target: &Path, kind: &str, pid: Option<u32>) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let suffix = pid.map_or(String::new(), |p| format!("-{p}"));
    target.with_file_name(format!(".{name}.preselect-{kind}{suffix}"))
}

fn parent(target: &Path) -> PathBuf {
    match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

impl Staging {
    /// Locks `target` and makes an empty staging folder beside it. Bad input when another
    /// preselect holds the lock or the parent folder cannot be written.
    pub fn begin(target: &Path) -> Result<Self, StagingError> {
        let dir = target.display().to_string();
        let cannot_create = |e: std::io::Error| StagingError::CannotCreate {
            dir: dir.clone(),
            reason: e.to_string(),
        };
        let not_writable = |e: std::io::Error| StagingError::NotWritable {
            dir: dir.clone(),
            reason: e.to_string(),
        };
        if target.exists() && !target.is_dir() {
            return Err(StagingError::CannotCreate {
                dir: dir.clone(),
                reason: "a file of that name exists".into(),
            });
        }
        std::fs::create_dir_all(parent(target)).map_err(cannot_create)?;
        let lock = lock(target)?;
        clear_stale(target);
        let dir = sibling(target, "staging", Some(std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir(&dir).map_err(not_writable)?;
        Ok(Self {
            target: target.to_path_buf(),
            dir,
            _lock: lock,
            committed: false,
        })
    }

    /// Where the command writes its files.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Swaps the staging folder in for the target: the old folder moves aside, the new one
    /// takes its name, the old one is removed. On an error the old folder is put back.
    pub fn commit(mut self) -> std::io::Result<()> {
        let old = sibling(&self.target, "old", Some(std::process::id()));
        let had_old = self.target.exists();
        if had_old {
            std::fs::rename(&self.target, &old)?;
        }
        if let Err(e) = std::fs::rename(&self.dir, &self.target) {
            if had_old {
                let _ = std::fs::rename(&old, &self.target);
            }
            return Err(e);
        }
        self.committed = true;
        if had_old {
            let _ = std::fs::remove_dir_all(&old);
        }
        Ok(())
    }
}

impl Staging {
    /// Moves every file of the staging folder into the target (made if missing), after
    /// removing the target's files that `stale` names: for a folder the command shares with
    /// other files (`train`'s). Each move is a rename, the whole done after all the work.
    pub fn commit_merge(mut self, stale: &dyn Fn(&str) -> bool) -> std::io::Result<()> {
        std::fs::create_dir_all(&self.target)?;
        for e in std::fs::read_dir(&self.target)?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_file() && stale(&name) {
                std::fs::remove_file(e.path())?;
            }
        }
        for e in std::fs::read_dir(&self.dir)?.flatten() {
            std::fs::rename(e.path(), self.target.join(e.file_name()))?;
        }
        self.committed = true;
        std::fs::remove_dir_all(&self.dir)
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Takes the advisory lock beside `target` and records this process in it.
fn lock(target: &Path) -> Result<File, StagingError> {
    let path = sibling(target, "lock", None);
    let mut f = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| StagingError::NotWritable {
            dir: target.display().to_string(),
            reason: e.to_string(),
        })?;
    if f.try_lock().is_err() {
        let mut pid = String::new();
        let _ = f.read_to_string(&mut pid);
        return Err(StagingError::Locked {
            dir: target.display().to_string(),
            pid: pid.trim().to_string(),
        });
    }
    let _ = f.set_len(0);
    let _ = f.rewind();
    let _ = write!(f, "{}", std::process::id());
    let _ = f.flush();
    Ok(f)
}

fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Removes the staging folders of dead runs beside `target`, and puts back a previous folder
/// a dead run had moved aside but not yet replaced. Call with the lock held.
pub fn clear_stale(target: &Path) {
    let Some(name) = target.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        return;
    };
    let Ok(entries) = std::fs::read_dir(parent(target)) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name().to_string_lossy().into_owned();
        for kind in ["staging", "old"] {
            let prefix = format!(".{name}.preselect-{kind}-");
            let Some(pid) = file
                .strip_prefix(&prefix)
                .and_then(|p| p.parse::<u32>().ok())
            else {
                continue;
            };
            if pid == std::process::id() || (alive(pid) && pid != 0) {
                continue;
            }
            if kind == "old" && !target.exists() {
                let _ = std::fs::rename(e.path(), target);
            } else {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn commit_replaces_the_folder_as_a_set() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("net-br-3.json"), "old").unwrap();
        std::fs::write(target.join("dataset.csv"), "old").unwrap();
        let s = Staging::begin(&target).unwrap();
        std::fs::write(s.dir().join("dataset.csv"), "new").unwrap();
        // Until the commit the old folder is untouched.
        assert_eq!(
            std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
            "old"
        );
        s.commit().unwrap();
        assert_eq!(names(&target), ["dataset.csv"]);
        assert_eq!(
            std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
            "new"
        );
        assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
    }

    #[test]
    fn an_uncommitted_staging_folder_leaves_the_old_folder_and_nothing_else() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("a"), "old").unwrap();
        {
            let s = Staging::begin(&target).unwrap();
            std::fs::write(s.dir().join("a"), "half").unwrap();
        }
        assert_eq!(std::fs::read_to_string(target.join("a")).unwrap(), "old");
        assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
    }

    #[test]
    fn a_second_writer_is_refused_while_the_first_holds_the_lock() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        let first = Staging::begin(&target).unwrap();
        let e = Staging::begin(&target).err().expect("locked");
        let msg = e.to_string();
        assert!(
            msg.contains("is being written by another preselect"),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("pid {}", std::process::id())),
            "{msg}"
        );
        drop(first);
        assert!(Staging::begin(&target).is_ok(), "free again once dropped");
    }

    #[test]
    fn a_merge_moves_the_files_in_and_drops_only_the_stale_ones() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("train");
        std::fs::create_dir(&target).unwrap();
        for f in ["dataset.csv", "net-br-3.json", "net-lm-1.json"] {
            std::fs::write(target.join(f), "old").unwrap();
        }
        let s = Staging::begin(&target).unwrap();
        std::fs::write(s.dir().join("net-br-1.json"), "new").unwrap();
        s.commit_merge(&|n| n.starts_with("net-br-")).unwrap();
        assert_eq!(
            names(&target),
            ["dataset.csv", "net-br-1.json", "net-lm-1.json"]
        );
    }

    #[test]
    fn only_empty_or_preselect_folders_may_be_replaced() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        assert!(check_replaceable(&target).is_ok());
        std::fs::create_dir(&target).unwrap();
        assert!(check_replaceable(&target).is_ok());
        std::fs::write(target.join("thesis.tex"), "mine").unwrap();
        let e = check_replaceable(&target).unwrap_err().to_string();
        assert!(e.contains("did not write"), "{e}");
        std::fs::write(target.join("summary.json"), "{}").unwrap();
        assert!(check_replaceable(&target).is_ok());
    }

    #[test]
    fn what_dead_runs_left_is_cleared_and_a_moved_folder_put_back() {
        let root = tempfile::tempdir().unwrap();
        let target = root.path().join("out");
        // A dead run's staging folder, and a previous folder a dead run moved aside.
        let dead = 999_999_999u32;
        std::fs::create_dir(sibling(&target, "staging", Some(dead))).unwrap();
        let old = sibling(&target, "old", Some(dead));
        std::fs::create_dir(&old).unwrap();
        std::fs::write(old.join("dataset.csv"), "previous").unwrap();
        let s = Staging::begin(&target).unwrap();
        assert_eq!(
            std::fs::read_to_string(target.join("dataset.csv")).unwrap(),
            "previous"
        );
        drop(s);
        assert_eq!(names(root.path()), [".out.preselect-lock", "out"]);
    }
}
