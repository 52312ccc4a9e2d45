//! Where the path meets trouble: the seams it crosses, the unfilled tiles it passes through
//! and, with obstacles, the steps whose rows' straight motion cuts one.

use super::walk::walk;
use crate::motion::Motion;
use crate::scenario::Grid;
use crate::smoothing::{Angles, compatible};

/// Where the path meets trouble.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Crossing {
    /// From tile a into tile b, whose best rows are not compatible.
    Seam { segment: usize, a: usize, b: usize },
    /// Through a tile holding fewer than `keep` rows (or an inactive one).
    Unfilled { segment: usize, tile: usize },
    /// From tile a into tile b, whose best rows are compatible but whose straight motion
    /// into each other cuts an obstacle or crosses links ([`Motion::passes`]): not a seam,
    /// yet a network that blends them cuts the obstacle there.
    Obstructed { segment: usize, a: usize, b: usize },
}

impl Crossing {
    pub fn segment(&self) -> usize {
        match *self {
            Crossing::Seam { segment, .. }
            | Crossing::Unfilled { segment, .. }
            | Crossing::Obstructed { segment, .. } => segment,
        }
    }

    /// A seam or an unfilled tile: the data itself is not one family there.
    pub fn breaks_family(&self) -> bool {
        !matches!(self, Crossing::Obstructed { .. })
    }
}

/// Seams and unfilled tiles along the path, in path order, and with `motion` the steps it
/// obstructs. `best[t]`: the best row of tile t; `full[t]`: whether it holds `keep` rows.
/// Where the walk steps diagonally (through a tile corner) it crosses a seam (an
/// obstruction) only if both ways round the corner do.
pub fn path_crossings(
    grid: &Grid,
    path: &[[f64; 2]],
    best: &[Option<Angles>],
    full: &[bool],
    (n, delta): (usize, f64),
    motion: Option<&Motion>,
) -> Vec<Crossing> {
    let apart = |a: usize, b: usize| match (best[a], best[b]) {
        (Some(x), Some(y)) => !compatible(&x[..n], &y[..n], delta),
        _ => false,
    };
    let blocked = |a: usize, b: usize| match (best[a], best[b], motion) {
        (Some(x), Some(y), Some(m)) => apart(a, b) || !m.passes(&x[..n], &y[..n]),
        _ => apart(a, b),
    };
    let around = |a: usize, b: usize, cut: &dyn Fn(usize, usize) -> bool| {
        let ((c0, r0), (c1, r1)) = (grid.col_row(a), grid.col_row(b));
        if c0 != c1 && r0 != r1 {
            [grid.index(c0, r1), grid.index(c1, r0)]
                .iter()
                .all(|&m| cut(a, m) || cut(m, b))
        } else {
            cut(a, b)
        }
    };
    let steps = walk(grid, path);
    let mut out = Vec::new();
    for (k, &(segment, t)) in steps.iter().enumerate() {
        if !full[t] {
            let c = Crossing::Unfilled { segment, tile: t };
            if !out.contains(&c) {
                out.push(c);
            }
        }
        let Some(&(_, prev)) = k.checked_sub(1).map(|j| &steps[j]) else {
            continue;
        };
        if around(prev, t, &apart) {
            out.push(Crossing::Seam {
                segment,
                a: prev,
                b: t,
            });
        } else if motion.is_some() && around(prev, t, &blocked) {
            out.push(Crossing::Obstructed {
                segment,
                a: prev,
                b: t,
            });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::smoothing::first_angle as pose;

    #[test]
    fn crossings_name_the_segment_and_need_both_ways_round_a_corner() {
        let g = Grid::for_test(3, 3);
        let side = g.side;
        let at = |c: f64, r: f64| [g.x_min + c * side, g.y_min + r * side];
        let full = vec![true; 9];
        // A path along row 0 from tile 0 to tile 2; a seam between 1 and 2.
        let best = vec![
            pose(0.0),
            pose(0.2),
            pose(1.0),
            pose(0.0),
            pose(0.0),
            pose(0.0),
            pose(0.0),
            pose(0.0),
            pose(0.0),
        ];
        let path = [at(0.5, 0.5), at(1.5, 0.5), at(2.5, 0.5)];
        let c = path_crossings(&g, &path, &best, &full, (7, 0.5), None);
        assert_eq!(
            c,
            vec![Crossing::Seam {
                segment: 1,
                a: 1,
                b: 2
            }]
        );
        // Through the corner of tiles 0, 1, 3, 4 (diagonally 0 -> 4): a seam on one side
        // only (0 | 1) does not count; on both sides (0 | 1 and 3 | 4) it does.
        let diag = [at(0.5, 0.5), at(1.5, 1.5)];
        let mut best = vec![pose(0.0); 9];
        best[1] = pose(1.0);
        assert!(path_crossings(&g, &diag, &best, &full, (7, 0.5), None).is_empty());
        best[3] = pose(1.0);
        best[4] = pose(1.0);
        assert_eq!(
            path_crossings(&g, &diag, &best, &full, (7, 0.5), None),
            vec![Crossing::Seam {
                segment: 0,
                a: 0,
                b: 4
            }]
        );
        // An unfilled tile on the path is named once, on the segment that enters it.
        let mut full = vec![true; 9];
        full[1] = false;
        let best = vec![pose(0.0); 9];
        assert_eq!(
            path_crossings(&g, &path, &best, &full, (7, 0.5), None),
            vec![Crossing::Unfilled {
                segment: 0,
                tile: 1
            }]
        );
    }
}
