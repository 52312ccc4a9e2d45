//! The manifest by which preselect knows its own output folders: who wrote the folder and
//! the name of every file it wrote there. A folder is replaced only if it holds nothing
//! else, so the manifest lists only what a command wrote, never what it found.

use std::io::Read;
use std::path::Path;

/// The manifest's file name, inside the folder it describes.
pub const MANIFEST: &str = ".preselect-manifest.json";

/// The largest manifest read: a run's lists a few dozen names.
pub const MAX_MANIFEST_BYTES: u64 = 1 << 20;

const WRITER: &str = "preselect";

/// What [`MANIFEST`] holds.
#[derive(serde::Serialize, serde::Deserialize)]
struct Manifest {
    written_by: String,
    files: Vec<String>,
}

/// Why a folder's manifest does not make it preselect's.
#[derive(Debug, thiserror::Error)]
pub enum ManifestError {
    #[error("no preselect manifest {MANIFEST}")]
    Missing,
    #[error("its manifest {MANIFEST} is not a regular file")]
    NotAFile,
    #[error("its manifest {MANIFEST} is {bytes} bytes, more than the 1 MiB a manifest may have")]
    TooLarge { bytes: u64 },
    #[error("its manifest {MANIFEST} cannot be read: {0}")]
    Read(String),
    #[error("its manifest {MANIFEST} is not valid JSON: {0}")]
    NotJson(String),
    #[error("its manifest {MANIFEST} is not a preselect manifest: {0}")]
    NotAManifest(String),
    #[error("its manifest {MANIFEST} was written by `{0}`, not preselect")]
    OtherWriter(String),
}

/// The files the manifest of `dir` lists.
pub fn read(dir: &Path) -> Result<Vec<String>, ManifestError> {
    let path = dir.join(MANIFEST);
    // Never through a planted link.
    let meta = match std::fs::symlink_metadata(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Err(ManifestError::Missing),
        Err(e) => return Err(ManifestError::Read(e.to_string())),
        Ok(m) => m,
    };
    if !meta.is_file() {
        return Err(ManifestError::NotAFile);
    }
    if meta.len() > MAX_MANIFEST_BYTES {
        return Err(ManifestError::TooLarge { bytes: meta.len() });
    }
    let mut text = String::new();
    std::fs::File::open(&path)
        .and_then(|f| f.take(MAX_MANIFEST_BYTES + 1).read_to_string(&mut text))
        .map_err(|e| ManifestError::Read(e.to_string()))?;
    if text.len() as u64 > MAX_MANIFEST_BYTES {
        return Err(ManifestError::TooLarge {
            bytes: text.len() as u64,
        });
    }
    let m: Manifest = serde_json::from_str(&text).map_err(|e| match e.classify() {
        serde_json::error::Category::Data => ManifestError::NotAManifest(e.to_string()),
        _ => ManifestError::NotJson(e.to_string()),
    })?;
    if m.written_by != WRITER {
        return Err(ManifestError::OtherWriter(m.written_by));
    }
    Ok(m.files)
}

/// Writes the manifest of `dir`, listing `files` (sorted, each once).
pub fn write(dir: &Path, mut files: Vec<String>) -> std::io::Result<()> {
    files.retain(|f| f != MANIFEST);
    files.sort();
    files.dedup();
    let m = Manifest {
        written_by: WRITER.into(),
        files,
    };
    let text = serde_json::to_string_pretty(&m).expect("names serialise") + "\n";
    super::write_atomic(&dir.join(MANIFEST), text.as_bytes())
}

/// Every entry of `dir` but the manifest: what a staging folder holds is what the command
/// wrote.
pub fn entries(dir: &Path) -> std::io::Result<Vec<String>> {
    std::fs::read_dir(dir)?
        .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| !n.as_ref().is_ok_and(|n| n == MANIFEST))
        .collect()
}

/// Whether `dir` is a folder preselect wrote whose manifest lists `name`.
pub fn manifest_lists(dir: &Path, name: &str) -> bool {
    read(dir).is_ok_and(|f| f.iter().any(|n| n == name))
}

/// Adds `names`, files a command has just written into `dir`, to its manifest where `dir`
/// is a folder preselect wrote (`view` and `eval --out`), so that it stays one preselect
/// may replace; nothing else in the folder is listed.
pub fn record_in_manifest(dir: &Path, names: &[&str]) -> std::io::Result<()> {
    match read(dir) {
        Ok(mut files) => {
            files.extend(names.iter().map(|n| n.to_string()));
            write(dir, files)
        }
        Err(_) => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recording_adds_only_the_named_files() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), vec!["dataset.csv".into()]).unwrap();
        std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
        std::fs::create_dir(dir.path().join("mydir")).unwrap();
        std::fs::write(dir.path().join("viewer.html"), "page").unwrap();
        record_in_manifest(dir.path(), &["viewer.html"]).unwrap();
        record_in_manifest(dir.path(), &["viewer.html"]).unwrap();
        assert_eq!(read(dir.path()).unwrap(), ["dataset.csv", "viewer.html"]);
        // A folder without a manifest gets none.
        let other = tempfile::tempdir().unwrap();
        record_in_manifest(other.path(), &["eval.csv"]).unwrap();
        assert!(matches!(read(other.path()), Err(ManifestError::Missing)));
    }

    #[test]
    fn a_broken_manifest_says_what_is_wrong() {
        let dir = tempfile::tempdir().unwrap();
        let cases: [(&str, &str); 6] = [
            (
                r#"{"written_by": "preselect", "files": ["a""#,
                "not valid JSON: EOF",
            ),
            (
                "",
                "not valid JSON: EOF while parsing a value at line 1 column 0",
            ),
            (
                r#"{"written_by": "preselect", "files": "a"}"#,
                "not a preselect manifest: invalid type",
            ),
            (
                r#"{"written_by": "preselect", "files": [], "files": []}"#,
                "not a preselect manifest: duplicate field `files`",
            ),
            (
                r#"{"written_by": "other", "files": []}"#,
                "written by `other`",
            ),
            (r#"{"files": []}"#, "missing field `written_by`"),
        ];
        for (text, needle) in cases {
            std::fs::write(dir.path().join(MANIFEST), text).unwrap();
            let e = read(dir.path()).unwrap_err().to_string();
            assert!(e.contains(needle), "{text:?}: {e}");
        }
    }

    #[test]
    fn a_manifest_over_one_mib_is_refused_unread() {
        let dir = tempfile::tempdir().unwrap();
        let f = std::fs::File::create(dir.path().join(MANIFEST)).unwrap();
        f.set_len(MAX_MANIFEST_BYTES + 1).unwrap();
        let e = read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("1048577 bytes") && e.contains("1 MiB"), "{e}");
        f.set_len(MAX_MANIFEST_BYTES).unwrap();
        // Exactly 1 MiB of zero bytes is read, and is no JSON.
        let e = read(dir.path()).unwrap_err().to_string();
        assert!(e.contains("not valid JSON"), "{e}");
    }
}
