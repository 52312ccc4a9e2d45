//! The staging folder of one command's outputs. `begin` locks the target folder (an advisory
//! lock on a file beside it), clears what dead runs left, and makes a fresh folder beside the
//! target; the command writes there; `commit` swaps it in with two renames and removes the
//! previous folder, so the target is always either the previous complete output or the new
//! one, and files the new run does not write do not survive. Dropped uncommitted, the
//! staging folder is removed.

use super::manifest::{self, MANIFEST, ManifestError};
use crate::error::{Classified, Opt, OptionError};
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The longest name a command writes inside its staging folder: the manifest's own, which
/// no temporary's ([`super::file::LONGEST_TEMPORARY`]) or output's name exceeds.
pub const LONGEST_ENTRY: usize = MANIFEST.len();
const _: () = assert!(super::file::LONGEST_TEMPORARY <= LONGEST_ENTRY);

#[derive(Debug, thiserror::Error)]
pub enum StagingError {
    #[error("{dir} is being written by another preselect (pid {pid})")]
    Locked { dir: String, pid: String },
    #[error("cannot create output folder {dir}: {reason}")]
    CannotCreate { dir: String, reason: String },
    #[error("output folder {dir} is not writable: {reason}")]
    NotWritable { dir: String, reason: String },
    #[error(
        "{dir} holds files preselect did not write ({why}); it would be replaced as a whole: choose another output folder or empty it"
    )]
    NotOurs { dir: String, why: String },
    #[error("the lock {lock} of output folder {dir} cannot be opened: {reason}")]
    BadLock {
        dir: String,
        lock: String,
        reason: String,
    },
    #[error("the output folder {dir}: {reason}")]
    BadTarget { dir: String, reason: String },
}

/// A folder a command may replace as a whole: missing, empty, or written by preselect and
/// holding only what preselect wrote (its manifest lists every entry), so that a mistyped
/// `--out` never takes a user's files with it.
pub fn check_replaceable(target: &Path) -> Result<(), StagingError> {
    let Ok(entries) = std::fs::read_dir(target) else {
        return Ok(());
    };
    let names: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != MANIFEST)
        .collect();
    let files = match manifest::read(target) {
        Ok(files) => files,
        Err(ManifestError::Missing) if names.is_empty() => return Ok(()),
        Err(e) => {
            return Err(StagingError::NotOurs {
                dir: target.display().to_string(),
                why: e.to_string(),
            });
        }
    };
    let mut foreign: Vec<&String> = names.iter().filter(|n| !files.contains(n)).collect();
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    let shown: Vec<&str> = foreign.iter().take(3).map(|s| s.as_str()).collect();
    let more = foreign.len().saturating_sub(3);
    let tail = if more > 0 {
        format!(" and {more} more")
    } else {
        String::new()
    };
    Err(StagingError::NotOurs {
        dir: target.display().to_string(),
        why: format!("{}{tail}", shown.join(", ")),
    })
}

/// The output folder `out` as the command will use it, checked before any work: a symbolic
/// link is followed once, here, so that the output goes where it points (and the link stays);
/// a dangling link or a loop, a file, `.`/`..`, the root or a mount point is refused, since
/// the folder is replaced by renames that those would break after all the work.
pub fn resolve_out(out: &Path) -> Result<PathBuf, StagingError> {
    let bad = |reason: String| StagingError::BadTarget {
        dir: out.display().to_string(),
        reason,
    };
    let target = match std::fs::symlink_metadata(out) {
        Ok(m) if m.file_type().is_symlink() => std::fs::canonicalize(out).map_err(|e| {
            bad(format!(
                "a symbolic link that leads to no folder (dangling or a loop): {e}"
            ))
        })?,
        _ => out.to_path_buf(),
    };
    let raw = target.to_string_lossy();
    let last = raw.trim_end_matches('/').rsplit('/').next().unwrap_or("");
    if last.is_empty() || last == "." || last == ".." {
        return Err(bad(
            "names no folder of its own (`.`, `..` or the root): the output folder is replaced as a whole; name a folder inside it, e.g. DIR/out".into(),
        ));
    }
    match std::fs::symlink_metadata(&target) {
        Ok(m) if !m.is_dir() => {
            return Err(bad("a file of that name exists, not a folder".into()));
        }
        Ok(m) => {
            if is_mount_point(&target, &m) {
                return Err(bad(
                    "a mount point: the output folder is replaced by renaming, which a mount point refuses; give a folder inside it, e.g. DIR/out".into(),
                ));
            }
        }
        Err(_) => {}
    }
    Ok(target)
}

/// Whether `dir` is a mount point: the kernel's word where it has one (`statx`'s
/// `STATX_ATTR_MOUNT_ROOT`, which sees a bind mount of the same file system too), else
/// whether it lies on another device than its parent.
#[cfg(unix)]
fn is_mount_point(dir: &Path, m: &std::fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    if mount_root(dir) == Some(true) {
        return true;
    }
    let parent = std::fs::canonicalize(dir)
        .ok()
        .and_then(|c| c.parent().map(Path::to_path_buf));
    match parent.and_then(|p| std::fs::metadata(p).ok()) {
        Some(pm) => pm.dev() != m.dev(),
        None => true,
    }
}

/// `statx`'s mount-root attribute of `dir`, where the kernel reports it (Linux 5.8 on).
#[cfg(target_os = "linux")]
fn mount_root(dir: &Path) -> Option<bool> {
    use rustix::fs::{AtFlags, CWD, StatxAttributes, StatxFlags};
    let flags = AtFlags::NO_AUTOMOUNT | AtFlags::SYMLINK_NOFOLLOW;
    let r = rustix::fs::statx(CWD, dir, flags, StatxFlags::empty()).ok()?;
    r.stx_attributes_mask
        .contains(StatxAttributes::MOUNT_ROOT)
        .then(|| r.stx_attributes.contains(StatxAttributes::MOUNT_ROOT))
}

#[cfg(all(unix, not(target_os = "linux")))]
fn mount_root(_dir: &Path) -> Option<bool> {
    None
}

#[cfg(not(unix))]
fn is_mount_point(_dir: &Path, _m: &std::fs::Metadata) -> bool {
    false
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
        let longest = dir.as_os_str().len() + 1 + LONGEST_ENTRY;
        let too_long = |e: std::io::Error| StagingError::BadTarget {
            dir: target.display().to_string(),
            reason: format!(
                "too long for the file system: the files written beside and inside it would have paths of up to {longest} bytes ({e}); choose a shorter path"
            ),
        };
        std::fs::create_dir(&dir).map_err(|e| {
            if super::file::too_long(&e) {
                too_long(e)
            } else {
                not_writable(e)
            }
        })?;
        let staging = Self {
            target: target.to_path_buf(),
            dir,
            _lock: lock,
            committed: false,
        };
        staging.probe_longest().map_err(|e| {
            if super::file::too_long(&e) {
                too_long(e)
            } else {
                not_writable(e)
            }
        })?;
        Ok(staging)
    }

    /// Creates and removes a file of the longest name the command writes here, so that a
    /// path too long for the file system is refused before the work, not after it.
    fn probe_longest(&self) -> std::io::Result<()> {
        let name = format!("{:-<LONGEST_ENTRY$}", ".preselect-probe");
        let probe = self.dir.join(name);
        OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe)?;
        std::fs::remove_file(probe)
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
        manifest::write(&self.dir, manifest::entries(&self.dir)?)?;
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
        // What the folder's manifest listed (checked replaceable before the work), less what
        // goes now, and what this command moves in: never a file it found there.
        let mut files = manifest::read(&self.target).unwrap_or_default();
        for e in std::fs::read_dir(&self.target)?.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_file() && stale(&name) {
                std::fs::remove_file(e.path())?;
                files.retain(|f| *f != name);
            }
        }
        for e in std::fs::read_dir(&self.dir)?.flatten() {
            std::fs::rename(e.path(), self.target.join(e.file_name()))?;
            files.push(e.file_name().to_string_lossy().into_owned());
        }
        self.committed = true;
        manifest::write(&self.target, files)?;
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
    let bad_lock = |reason: String| StagingError::BadLock {
        dir: target.display().to_string(),
        lock: path.display().to_string(),
        reason,
    };
    let mut options = OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    // A link planted where the lock goes must not redirect the pid written into it.
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut options, libc::O_NOFOLLOW);
    let mut f = options.open(&path).map_err(|e| match lock_problem(&e) {
        Some(LockProblem::Link) => bad_lock("it is a symbolic link; remove it".into()),
        Some(LockProblem::TooLong) => bad_lock(format!(
            "its name is too long for the file system ({e}); choose a shorter output folder name"
        )),
        None if path.is_dir() => bad_lock("a folder is in its place; remove it".into()),
        None => StagingError::NotWritable {
            dir: target.display().to_string(),
            reason: e.to_string(),
        },
    })?;
    if !f.metadata().is_ok_and(|m| m.is_file()) {
        return Err(bad_lock("not a regular file; remove it".into()));
    }
    check_lock_owner(&f).map_err(bad_lock)?;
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

/// A lock file this process may write its pid into: its only name (`O_NOFOLLOW` stops
/// symbolic links, not a hard link planted to another file) and this user's.
#[cfg(unix)]
fn check_lock_owner(f: &File) -> Result<(), String> {
    use std::os::unix::fs::MetadataExt;
    let m = f.metadata().map_err(|e| e.to_string())?;
    if m.nlink() > 1 {
        return Err(format!(
            "it has {} hard links, so writing it would change another file; remove it",
            m.nlink()
        ));
    }
    let me = rustix::process::geteuid().as_raw();
    if m.uid() != me {
        return Err(format!(
            "it belongs to another user (uid {}, this process runs as uid {me}); remove it",
            m.uid()
        ));
    }
    Ok(())
}

#[cfg(not(unix))]
fn check_lock_owner(_f: &File) -> Result<(), String> {
    Ok(())
}

enum LockProblem {
    Link,
    TooLong,
}

#[cfg(unix)]
fn lock_problem(e: &std::io::Error) -> Option<LockProblem> {
    match e.raw_os_error() {
        Some(libc::ELOOP) => Some(LockProblem::Link),
        Some(libc::ENAMETOOLONG) => Some(LockProblem::TooLong),
        _ => None,
    }
}

#[cfg(not(unix))]
fn lock_problem(_e: &std::io::Error) -> Option<LockProblem> {
    None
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

impl Classified for StagingError {
    /// An output folder that may not or cannot be used, found before any work.
    fn is_bad_input(&self) -> bool {
        true
    }

    fn option(&self) -> Option<OptionError> {
        match self {
            StagingError::BadTarget { dir, reason } => {
                Some(OptionError::new(Opt::OutFolder, dir, reason.clone()))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;
