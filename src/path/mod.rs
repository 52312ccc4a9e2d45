//! The path's poses (SPEC 6c, issue 20): between the area's smoothing and the dataset. Growth
//! one tile at a time never looks back, so a family that cannot continue along the path ends
//! in a seam on it; here the poses of the tiles the path passes through are chosen jointly
//! instead ([`plan`]), and the path is checked for what it still crosses.
//!
//! - [`walk`]: the tiles the path passes through, in order, and the tiles near it.
//! - [`chain`]: one pose per path tile, consecutive poses compatible and their motion clear,
//!   by a Viterbi pass forward and backward, repairing a dead step before cutting the chain.
//! - [`lift`]: the chain walked again off the obstacles where it grazes them.
//! - [`crossings`]: the seams, unfilled tiles and obstructed steps the path meets.
//!
//! The smoothing lays the chain's poses as given ([`crate::smoothing::Link`]) and grows the
//! area from them; this stage uses the smoothing's rules and compatibility, never its pass.

pub mod chain;
pub mod crossings;
pub mod lift;
pub mod walk;

use crate::smoothing::{self, Repair, Rules};
use crate::tiles::Sample;

pub use chain::{Break, Chain};
pub use crossings::{Crossing, path_crossings};
pub use walk::{NEAR_PATH, near_path, path_tiles};

/// The path's chain through the family that grows from tile `start` (its tiles' poses
/// preferred where they continue), lifted off the obstacles where a walk keeps more
/// clearance. `pools` (per tile, best first) gain what repair draws on the way.
pub fn plan<R: Repair>(
    rules: &Rules,
    path: &[[f64; 2]],
    pools: &mut [Vec<Sample>],
    start: usize,
    repair: &mut R,
) -> Result<Chain, R::Error> {
    let family = smoothing::start::family(rules, pools, start);
    chain::choose(rules, path, pools, &family, repair)
}
