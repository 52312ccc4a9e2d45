//! Files and folders: every output is written whole or not at all. One file goes through a
//! temporary name and a rename, or in place where it is a device or a FIFO ([`file`]); a
//! command's whole output folder is built in a staging folder beside it and swapped in at
//! the end ([`Staging`]), under an advisory lock, so a failure or an interrupt leaves the
//! previous complete folder; a folder's [`manifest`] names the files preselect wrote there.

pub mod file;
pub mod manifest;
mod staging;

pub use file::{BadFile, OutFile, abandon_temporaries, check_file_out, write_atomic};
pub use manifest::{MANIFEST, ManifestError, manifest_lists, record_in_manifest};
pub use staging::{
    LONGEST_ENTRY, Staging, StagingError, check_replaceable, clear_stale, resolve_out,
};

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
