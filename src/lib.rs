//! preselect: neural inverse kinematics of redundant planar manipulators, trained on
//! Monte-Carlo data preselected by feasibility and fitness functions.
//!
//! Pipeline, one module per stage: [`scenario`] -> [`sampling`] (cpu | gpu) -> [`tiles`]
//! (pools) -> [`smoothing`] (smoothing, refinement) -> [`dataset`] -> [`nn`] (training)
//! -> [`eval`].

pub mod arm;
pub mod eval;
pub mod nn;
pub mod scenario;
