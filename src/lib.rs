//! preselect: neural inverse kinematics of redundant planar manipulators, trained on
//! Monte-Carlo data preselected by feasibility and fitness functions.
//!
//! Pipeline, one module per stage: [`scenario`] -> [`sampling`] (cpu | gpu) -> [`tiles`]
//! (pools) -> [`smoothing`] (smoothing, refinement) -> [`dataset`].

pub mod arm;
pub mod bench;
pub mod dataset;
pub mod generate;
pub mod geometry;
pub mod sampling;
pub mod scenario;
pub mod smoothing;
pub mod tiles;
