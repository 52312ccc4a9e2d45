//! Files and folders: every output is written whole or not at all. One file goes through a
//! temporary name and a rename ([`write_atomic`]); a command's whole output folder is
//! built in a staging folder beside it and swapped in at the end ([`Staging`]), under an
//! advisory lock, so a failure or an interrupt leaves the previous complete folder.

mod staging;

pub use staging::{
    MANIFEST, Staging, StagingError, check_replaceable, clear_stale, manifest_lists,
    record_in_manifest, resolve_out,
};

use std::io::Write;
use std::path::Path;

/// The columns of `dataset.csv` for an arm of `n` links, written by [`crate::dataset`] and
/// read by [`crate::nn::data`]: tile, end point, angles (radians), fitness.
pub fn dataset_columns(n: usize) -> Vec<String> {
    let mut h: Vec<String> = ["tile_col", "tile_row", "x", "y"]
        .map(String::from)
        .to_vec();
    h.extend((1..=n).map(|i| format!("beta_{i}")));
    h.push("fitness".into());
    h
}

/// Writes `bytes` to `path` through a temporary file in the same directory. The temporary
/// is created new (`O_EXCL`) under an unpredictable name, so a link planted beside `path`
/// is never written through; only the final rename touches `path` itself.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let prefix = format!(".{name}.");
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix).suffix(".tmp");
    // The final file's mode as `File::create` would give it (0666 less the umask), not
    // tempfile's private 0600.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let mut tmp = builder.tempfile_in(dir)?;
    tmp.write_all(bytes)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}
