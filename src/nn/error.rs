//! What the network stage refuses or fails with, and which of it is the user's input.

use super::{DataError, Method};
use crate::error::{Classified, OptionError};

/// Bad input other than a dataset's content: network files, options, a scenario that does
/// not fit the network. Like [`DataError`], always exit code 2.
#[derive(Debug, thiserror::Error)]
pub enum NnError {
    #[error("cannot read network {file}: {reason}")]
    NetRead { file: String, reason: String },
    #[error("{file}: not a network file: {reason}")]
    NetFormat { file: String, reason: String },
    #[error("the network has {net} outputs but scenario `{scenario}` has {links} links")]
    OutputsMismatch {
        net: usize,
        links: usize,
        scenario: String,
    },
    #[error("the network has {net} outputs but dataset {file} has {data} angle columns")]
    DataMismatch {
        net: usize,
        data: usize,
        file: String,
    },
    #[error(
        "the arm has {links} links but dataset {file} has {data} angle columns; the end-point \
         term needs the arm the dataset was generated for"
    )]
    LinksMismatch {
        links: usize,
        data: usize,
        file: String,
    },
    #[error("{0}")]
    Options(String),
    #[error(transparent)]
    Option(#[from] OptionError),
    #[error(transparent)]
    Data(#[from] DataError),
    /// The network's pose at a path point is not finite: the evaluation failed (exit 1).
    #[error("the network gives no finite pose at path point ({}, {}): reached {reached:?}", target[0], target[1])]
    NonFiniteOutput { target: [f64; 2], reached: [f64; 2] },
    /// The run failed (exit 1), not the input: nothing is written.
    #[error(
        "{method} training on {file} diverged after {epochs} epochs (a weight or the error is no longer finite); nothing was written"
    )]
    Diverged {
        method: Method,
        epochs: usize,
        file: String,
    },
    #[error(
        "no path point of scenario `{scenario}` lies in its tile grid, so no tile is near the path"
    )]
    PathOutsideGrid { scenario: String },
    /// The caller stopped the training ([`crate::progress::Progress::cancelled`]).
    #[error("training cancelled")]
    Cancelled,
}

impl Classified for NnError {
    /// All but a training that diverged and a network without a finite pose: those are
    /// the work failing on input that was good.
    fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            NnError::Diverged { .. } | NnError::NonFiniteOutput { .. } | NnError::Cancelled
        )
    }

    fn option(&self) -> Option<OptionError> {
        match self {
            NnError::Option(e) => Some(e.clone()),
            _ => None,
        }
    }
}
