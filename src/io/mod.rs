//! Files and folders: every output is written whole or not at all. One file goes through a
//! temporary name and a rename ([`write_atomic`]); a command's whole output folder is
//! built in a staging folder beside it and swapped in at the end ([`Staging`]), under an
//! advisory lock, so a failure or an interrupt leaves the previous complete folder.

mod staging;

pub use staging::{Staging, StagingError, check_replaceable, clear_stale};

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

/// Writes `bytes` to `path` through a temporary file in the same directory.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp"));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
