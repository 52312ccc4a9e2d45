//! One output file, written whole or not at all. A regular file (or a missing one) is
//! replaced by renaming a complete temporary over it. A character device or a FIFO
//! (`/dev/null`, `/dev/stdout`, a pipe) is written in place: renaming over it would put a
//! regular file where the device was (run as root, over the machine's `/dev/null`).
//! Anything else is refused. While a temporary exists this process lists it, so that a
//! signal handler can remove it and stop any rename after it ([`abandon_temporaries`]).

use crate::error::Classified;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// How much of the file's name its temporary keeps: a long name would otherwise make the
/// temporary's path, not the file's, the one too long for the file system.
const NAME_KEPT: usize = 12;

/// Random characters in a temporary's name.
const RANDOM: usize = 6;

/// The longest name a temporary gets: `.` + the kept name + `.` + random + `.tmp`.
pub const LONGEST_TEMPORARY: usize = 1 + NAME_KEPT + 1 + RANDOM + 4;

/// A file that cannot be an output, found before any work.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {reason}")]
pub struct BadFile {
    pub file: String,
    pub reason: String,
}

/// Where the bytes of an output go.
enum Destination {
    /// A regular file or a missing one at this path (a link's target): a temporary is
    /// renamed over it.
    Replace(PathBuf),
    /// A character device or a FIFO: opened and written as it is.
    InPlace,
}

/// How `path` is written, or why it cannot be.
fn destination(path: &Path) -> Result<Destination, String> {
    let meta = match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Ok(Destination::Replace(path.to_path_buf()));
        }
        Err(e) => return Err(e.to_string()),
        Ok(m) => m,
    };
    if !meta.file_type().is_symlink() {
        return by_type(&meta, || Ok(path.to_path_buf()));
    }
    match std::fs::metadata(path) {
        Ok(target) => by_type(&target, || {
            std::fs::canonicalize(path).map_err(|e| format!("its link cannot be followed: {e}"))
        }),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Err(
            "a symbolic link that leads to no file (dangling); remove it or name its target".into(),
        ),
        Err(e) => Err(format!(
            "a symbolic link that cannot be followed (a loop?): {e}"
        )),
    }
}

/// The destination for a file of type `meta`; `real` names a regular file's own path.
fn by_type(
    meta: &std::fs::Metadata,
    real: impl FnOnce() -> Result<PathBuf, String>,
) -> Result<Destination, String> {
    let t = meta.file_type();
    if t.is_file() {
        return real().map(Destination::Replace);
    }
    if t.is_dir() {
        return Err("a folder; name a file".into());
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_char_device() || t.is_fifo() {
            return Ok(Destination::InPlace);
        }
        if t.is_block_device() {
            return Err("a block device, whose data an output would overwrite; name a file".into());
        }
    }
    Err("neither a regular file, a character device nor a FIFO; name a file".into())
}

/// Checks, before any work, that `path` can take an output: a regular file or a new one in
/// a folder that can be written, or a character device or FIFO (written in place), and not
/// inside a folder preselect wrote (whose manifest would no longer tell its files), unless
/// the file goes straight into `own`, the folder it belongs to (a run's page).
pub fn check_file_out(path: &Path, own: Option<&Path>) -> Result<(), BadFile> {
    let bad = |reason: String| BadFile {
        file: path.display().to_string(),
        reason,
    };
    let real = match destination(path).map_err(bad)? {
        Destination::InPlace => return Ok(()),
        Destination::Replace(real) => real,
    };
    let parent = parent(&real);
    let folder = std::fs::canonicalize(parent).map_err(|e| {
        bad(format!(
            "its folder {} cannot be used: {e}",
            parent.display()
        ))
    })?;
    if !folder.is_dir() {
        return Err(bad(format!("{} is not a folder", parent.display())));
    }
    let own = own.and_then(|d| std::fs::canonicalize(d).ok());
    let inside = match own {
        Some(own) if own == folder => None,
        _ => folder
            .ancestors()
            .find(|a| a.join(super::MANIFEST).exists()),
    };
    if let Some(ours) = inside {
        return Err(bad(format!(
            "inside {}, a folder preselect wrote (it holds {}), whose files it would replace; write it elsewhere",
            ours.display(),
            super::MANIFEST
        )));
    }
    temporary(&real).map(drop).map_err(|e| {
        bad(if too_long(&e) {
            format!("the path is too long for the file system ({e}); choose a shorter one")
        } else {
            format!("its folder {} cannot be written: {e}", parent.display())
        })
    })
}

/// Whether `path` is written in place: a character device or a FIFO, or a link to one.
pub fn is_in_place(path: &Path) -> bool {
    matches!(destination(path), Ok(Destination::InPlace))
}

/// Whether `e` says a name or a path is longer than the file system takes.
pub(crate) fn too_long(e: &std::io::Error) -> bool {
    #[cfg(unix)]
    {
        e.raw_os_error() == Some(libc::ENAMETOOLONG)
    }
    #[cfg(not(unix))]
    {
        let _ = e;
        false
    }
}

fn parent(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A new temporary beside `path`, created new (`O_EXCL`) under an unpredictable name, so
/// that a link planted there is never written through.
fn temporary(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let kept: String = name.chars().take(NAME_KEPT).collect();
    // A multi-byte name is cut by characters; keep the bound on bytes too.
    let kept = if kept.len() > NAME_KEPT {
        name.chars()
            .filter(char::is_ascii_alphanumeric)
            .take(NAME_KEPT)
            .collect()
    } else {
        kept
    };
    let prefix = format!(".{kept}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp").rand_bytes(RANDOM);
    // The final file's mode as `File::create` would give it (0666 less the umask), not
    // tempfile's private 0600.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    builder.tempfile_in(parent(path))
}

/// The temporaries this process has open and the files it has renamed into place.
struct Registry {
    open: Vec<PathBuf>,
    written: Vec<PathBuf>,
}

static REGISTRY: Mutex<Registry> = Mutex::new(Registry {
    open: Vec::new(),
    written: Vec::new(),
});

fn registry() -> MutexGuard<'static, Registry> {
    REGISTRY.lock().unwrap_or_else(|p| p.into_inner())
}

/// The temporaries removed by [`abandon_temporaries`]; while it lives, no write of this
/// process renames a temporary into place.
pub struct Abandoned {
    registry: MutexGuard<'static, Registry>,
}

impl Abandoned {
    /// The files this process had already written whole (through a temporary).
    pub fn written(&self) -> &[PathBuf] {
        &self.registry.written
    }
}

/// Removes every temporary this process has open and holds back every rename still to
/// come, for a signal handler that ends the process next.
pub fn abandon_temporaries() -> Abandoned {
    let mut registry = registry();
    for tmp in registry.open.drain(..) {
        let _ = std::fs::remove_file(tmp);
    }
    Abandoned { registry }
}

/// An output file being written: a listed temporary, or a device or FIFO opened in place.
pub struct OutFile {
    /// Taken by [`OutFile::finish`].
    target: Option<Target>,
}

enum Target {
    Temporary {
        tmp: tempfile::NamedTempFile,
        path: PathBuf,
    },
    InPlace(File, PathBuf),
}

impl OutFile {
    /// Opens the output `path` (see the module's rules; refused as `InvalidInput`).
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let refused = |reason| std::io::Error::new(std::io::ErrorKind::InvalidInput, reason);
        let target = match destination(path).map_err(refused)? {
            Destination::InPlace => Target::InPlace(
                OpenOptions::new().write(true).open(path)?,
                path.to_path_buf(),
            ),
            Destination::Replace(real) => {
                let mut registry = registry();
                let tmp = temporary(&real)?;
                registry.open.push(tmp.path().to_path_buf());
                Target::Temporary { tmp, path: real }
            }
        };
        Ok(Self {
            target: Some(target),
        })
    }

    pub fn write_all(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        match &mut self.target {
            Some(Target::Temporary { tmp, .. }) => tmp.write_all(bytes),
            Some(Target::InPlace(f, _)) => f.write_all(bytes),
            None => unreachable!("written only before finish"),
        }
    }

    /// Puts the whole file in place: syncs the temporary and renames it over the path.
    pub fn finish(mut self) -> std::io::Result<()> {
        let (tmp, path) = match self.target.take() {
            Some(Target::InPlace(mut f, path)) => {
                f.flush()?;
                registry().written.push(path);
                return Ok(());
            }
            Some(Target::Temporary { tmp, path }) => (tmp, path),
            None => unreachable!("finished once"),
        };
        let name = tmp.path().to_path_buf();
        if let Err(e) = tmp.as_file().sync_all() {
            registry().open.retain(|p| *p != name);
            return Err(e);
        }
        let mut registry = registry();
        registry.open.retain(|p| *p != name);
        tmp.persist(&path).map_err(|e| e.error)?;
        registry.written.push(path);
        Ok(())
    }
}

impl Drop for OutFile {
    /// An unfinished temporary is removed (by its own drop) and no longer listed.
    fn drop(&mut self) {
        if let Some(Target::Temporary { tmp, .. }) = &self.target {
            let name = tmp.path().to_path_buf();
            registry().open.retain(|p| *p != name);
        }
    }
}

/// Writes `bytes` to `path` whole or not at all (see the module's rules).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = OutFile::create(path)?;
    f.write_all(bytes)?;
    f.finish()
}

#[cfg(all(test, unix))]
mod tests {
    use super::*;

    fn fifo(path: &Path) {
        let status = std::process::Command::new("mkfifo")
            .arg(path)
            .status()
            .unwrap();
        assert!(status.success());
    }

    /// Reads `path` to its end on a thread (a FIFO's writer waits for a reader).
    fn reader(path: &Path) -> std::thread::JoinHandle<Vec<u8>> {
        let path = path.to_path_buf();
        std::thread::spawn(move || std::fs::read(path).unwrap())
    }

    fn is_fifo(path: &Path) -> bool {
        use std::os::unix::fs::FileTypeExt;
        std::fs::symlink_metadata(path)
            .unwrap()
            .file_type()
            .is_fifo()
    }

    #[test]
    fn a_fifo_and_a_link_to_one_are_written_in_place_and_stay() {
        let dir = tempfile::tempdir().unwrap();
        let pipe = dir.path().join("pipe");
        fifo(&pipe);
        let link = dir.path().join("link");
        std::os::unix::fs::symlink(&pipe, &link).unwrap();
        for path in [&pipe, &link] {
            let r = reader(&pipe);
            write_atomic(path, b"x,y\n1,2\n").unwrap();
            assert_eq!(r.join().unwrap(), b"x,y\n1,2\n");
            assert!(is_fifo(&pipe), "still a FIFO");
        }
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
        assert!(check_file_out(&pipe, None).is_ok());
        // Nothing was left beside them.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn a_link_to_a_regular_file_replaces_its_target_and_stays() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.csv");
        std::fs::write(&real, "old").unwrap();
        let link = dir.path().join("link.csv");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_atomic(&link, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&real).unwrap(), "new");
        assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    }

    #[test]
    fn folders_sockets_and_dangling_links_are_refused_and_left() {
        let dir = tempfile::tempdir().unwrap();
        let sock = dir.path().join("sock");
        let _listener = std::os::unix::net::UnixListener::bind(&sock).unwrap();
        let dangling = dir.path().join("dangling");
        std::os::unix::fs::symlink(dir.path().join("nowhere"), &dangling).unwrap();
        for (path, needle) in [
            (dir.path().to_path_buf(), "a folder"),
            (sock.clone(), "neither a regular file"),
            (dangling.clone(), "dangling"),
        ] {
            let e = check_file_out(&path, None).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
            assert!(write_atomic(&path, b"x").is_err());
        }
        assert!(!dir.path().join("nowhere").exists());
        use std::os::unix::fs::FileTypeExt;
        assert!(
            std::fs::symlink_metadata(&sock)
                .unwrap()
                .file_type()
                .is_socket()
        );
    }

    #[test]
    fn a_file_inside_a_preselect_folder_is_refused_but_in_its_own() {
        let dir = tempfile::tempdir().unwrap();
        let run = dir.path().join("run");
        std::fs::create_dir_all(run.join("sub")).unwrap();
        std::fs::write(run.join(super::super::MANIFEST), "{}").unwrap();
        for path in [run.join("dataset.csv"), run.join("sub/answers.csv")] {
            let e = check_file_out(&path, None).unwrap_err().to_string();
            assert!(e.contains("a folder preselect wrote"), "{e}");
        }
        assert!(check_file_out(&run.join("viewer.html"), Some(&run)).is_ok());
        assert!(check_file_out(&dir.path().join("answers.csv"), None).is_ok());
    }

    #[test]
    fn temporaries_are_short_and_listed_until_renamed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a-rather-long-file-name-of-answers.csv");
        let mut f = OutFile::create(&path).unwrap();
        let tmp: Vec<String> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(tmp.len(), 1);
        assert!(tmp[0].len() <= LONGEST_TEMPORARY, "{}", tmp[0]);
        assert!(tmp[0].starts_with(".a-rather-lon") && tmp[0].ends_with(".tmp"));
        assert!(registry().open.iter().any(|p| p.ends_with(&tmp[0])));
        f.write_all(b"done").unwrap();
        f.finish().unwrap();
        assert!(!registry().open.iter().any(|p| p.ends_with(&tmp[0])));
        assert!(registry().written.contains(&path));
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "done");
    }
}
impl Classified for BadFile {
    /// An output file that may not or cannot be written, found before any work.
    fn is_bad_input(&self) -> bool {
        true
    }
}
