//! Seams: adjacent tiles whose best rows are not compatible. Around an obstacle the poses
//! reaching under, beside and over it can belong to different families, and no continuous
//! family covers every tile; the data then holds a seam, the network is wrong near it, and
//! the user is told where it is (whether the path crosses one is the path stage's:
//! [`crate::path::crossings`]).

use super::{Angles, compatible};
use crate::scenario::Grid;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Seam {
    /// Adjacent tiles (or voxels: sharing a face), a < b, both holding rows.
    pub a: usize,
    pub b: usize,
    /// The joint (0-based) whose best-row angles differ most, and by how much (radians).
    pub joint: usize,
    pub difference: f64,
}

/// Every seam of the grid, tiles in row-major order. `best[t]`: the best row of tile t.
pub fn seams(grid: &Grid, best: &[Option<Angles>], n: usize, delta: f64) -> Vec<Seam> {
    let mut out = Vec::new();
    for a in 0..grid.len() {
        let Some(ba) = best[a] else { continue };
        // The neighbours after it: +x, +y (and +z), each pair once.
        for b in grid.neighbours(a).filter(|&b| b > a) {
            let Some(bb) = best[b] else { continue };
            if !compatible(&ba[..n], &bb[..n], delta) {
                let (joint, difference) = (0..n)
                    .map(|i| (i, (ba[i] as f64 - bb[i] as f64).abs()))
                    .fold((0, 0.0), |m, d| if d.1 > m.1 { d } else { m });
                out.push(Seam {
                    a,
                    b,
                    joint,
                    difference,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::smoothing::first_angle as pose;

    #[test]
    fn a_seam_is_an_adjacent_pair_beyond_delta_and_nothing_else() {
        let g = Grid::for_test(3, 2);
        // Row 0: 0.0, 0.4, 1.2; row 1: 0.0, None, 0.9 (diagonal 0.4 -> 0.9 is not adjacent).
        let best = vec![pose(0.0), pose(0.4), pose(1.2), pose(0.0), None, pose(0.9)];
        let s = seams(&g, &best, 7, 0.5);
        let pairs: Vec<(usize, usize)> = s.iter().map(|s| (s.a, s.b)).collect();
        assert_eq!(pairs, vec![(1, 2)]);
        assert_eq!(s[0].joint, 0);
        assert!((s[0].difference - 0.8).abs() < 1e-6);
        // Exactly delta apart is compatible.
        let best = vec![pose(0.0), pose(0.5), None, None, None, None];
        assert!(seams(&g, &best, 7, 0.5).is_empty());
    }
}
