//! What `view` refuses or fails with, and which of it is the user's input.

use crate::error::{Classified, Opt, OptionError};

#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    #[error("{dir} is not a run folder: {reason}")]
    NotARunFolder { dir: String, reason: String },
    #[error("cannot read {file}: {reason}")]
    Read { file: String, reason: String },
    #[error("{file}: {reason}")]
    Format { file: String, reason: String },
    #[error("cannot write {file}: {reason}")]
    Write { file: String, reason: String },
    #[error("the output file {file}: {reason}")]
    BadOut { file: String, reason: String },
    #[error("cannot write the page {file}: {reason}")]
    BadPage { file: String, reason: String },
    #[error("{0}")]
    Net(String),
    #[error("{0}")]
    Data(String),
}

impl Classified for ViewerError {
    /// Everything but a failed write is a problem of the run folder given.
    fn is_bad_input(&self) -> bool {
        !matches!(self, ViewerError::Write { .. })
    }

    fn option(&self) -> Option<OptionError> {
        match self {
            ViewerError::BadOut { file, reason } => {
                Some(OptionError::new(Opt::OutFile, file, reason.clone()))
            }
            _ => None,
        }
    }
}
