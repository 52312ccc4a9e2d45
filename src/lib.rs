//! preselect: neural inverse kinematics of redundant planar manipulators, trained on
//! Monte-Carlo data preselected by feasibility and fitness functions.
//!
//! Pipeline, one module per stage: [`scenario`] -> [`sampling`] (cpu | gpu) -> [`tiles`]
//! (pools) -> [`smoothing`] (the passes, the path's chain, the allowed boxes) -> [`dataset`]
//! -> [`nn`] (training) -> [`eval`] with [`check`] and [`readjust`], and [`solve`] (the
//! network as an IK solver over the whole covered area) -> [`render`] (figures)
//! and [`viewer`] (the interactive page). [`generate`] runs the first stages (sampling into
//! pools, smoothing with repair, refinement, selection); [`experiment`] runs them all, as
//! `preselect run` does; [`io`] writes every file atomically, into folders staged whole.

pub mod arm;
pub mod bench;
pub mod check;
pub mod dataset;
pub mod error;
pub mod eval;
pub mod experiment;
pub mod generate;
pub mod geometry;
pub mod io;
pub mod motion;
pub mod nn;
pub mod path;
pub mod progress;
pub mod readjust;
pub mod render;
pub mod sampling;
pub mod scenario;
pub mod smoothing;
pub mod solve;
pub mod tiles;
pub mod viewer;
