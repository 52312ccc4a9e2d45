//! A CSV file read by header name, every error naming the file, the line and the column.

use super::{RawTable, ViewerError};
use std::path::Path;
use std::str::FromStr;

/// A CSV file read by column name, so that columns added later do not break the page.
pub(super) struct Table {
    file: String,
    header: Vec<String>,
    pub(super) records: Vec<csv::StringRecord>,
}

/// The largest run-folder file the page embeds: 64 MiB (an `obstacle-refined` run's
/// largest, `dataset.csv`, is about 300 KB).
pub const MAX_FILE_BYTES: u64 = 64 << 20;

/// Refuses a file over [`MAX_FILE_BYTES`] before reading it.
pub(super) fn check_size(path: &Path) -> Result<(), ViewerError> {
    match std::fs::metadata(path) {
        Ok(m) if m.len() > MAX_FILE_BYTES => Err(ViewerError::Format {
            file: path.display().to_string(),
            reason: format!(
                "{} bytes, over the viewer's limit of {MAX_FILE_BYTES} (64 MiB) per file",
                m.len()
            ),
        }),
        _ => Ok(()),
    }
}

impl Table {
    pub(super) fn read(path: &Path) -> Result<Self, ViewerError> {
        check_size(path)?;
        let file = path.display().to_string();
        let text = std::fs::read(path).map_err(|e| ViewerError::Read {
            file: file.clone(),
            reason: e.to_string(),
        })?;
        let format = |e: csv::Error| ViewerError::Format {
            file: file.clone(),
            reason: e.to_string(),
        };
        let mut reader = csv::Reader::from_reader(text.as_slice());
        let header = reader
            .headers()
            .map_err(format)?
            .iter()
            .map(|h| h.trim().to_string())
            .collect();
        let records = reader.records().collect::<Result<_, _>>().map_err(format)?;
        Ok(Self {
            file,
            header,
            records,
        })
    }

    pub(super) fn col(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    pub(super) fn need(&self, name: &str) -> Result<usize, ViewerError> {
        self.col(name).ok_or_else(|| ViewerError::Format {
            file: self.file.clone(),
            reason: format!("no column `{name}` in its header"),
        })
    }

    pub(super) fn error(&self, rec: &csv::StringRecord, reason: String) -> ViewerError {
        let line = rec.position().map_or(0, |p| p.line());
        ViewerError::Format {
            file: self.file.clone(),
            reason: format!("line {line}: {reason}"),
        }
    }

    pub(super) fn parse<T: FromStr>(
        &self,
        rec: &csv::StringRecord,
        i: usize,
    ) -> Result<T, ViewerError> {
        let v = rec[i].trim();
        v.parse().map_err(|_| {
            self.error(
                rec,
                format!("column `{}` holds `{v}`, not a count", self.header[i]),
            )
        })
    }

    pub(super) fn raw(&self) -> RawTable {
        RawTable {
            columns: self.header.clone(),
            rows: self
                .records
                .iter()
                .map(|r| r.iter().map(|c| c.trim().to_string()).collect())
                .collect(),
        }
    }
}
