//! Seams: adjacent tiles whose best rows are not compatible. Around an obstacle the poses
//! reaching under, beside and over it can belong to different families, and no continuous
//! family covers every tile; the data then holds a seam, the network is wrong near it, and
//! the user is told where it is and whether the path crosses it.

use super::{Angles, Motion, compatible};
use crate::scenario::Grid;

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Seam {
    /// 4-adjacent tiles, a < b, both holding rows.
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
        let (c, r) = grid.col_row(a);
        let right = (c + 1 < grid.cols).then(|| grid.index(c + 1, r));
        let up = (r + 1 < grid.rows).then(|| grid.index(c, r + 1));
        for b in [right, up].into_iter().flatten() {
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

/// The tiles the path passes through, walked in steps of an eighth of a tile: (segment,
/// tile) in path order, a tile listed again only when the walk leaves and re-enters it.
/// Segment i runs from path point i to i + 1; a one-point path has segment 0.
pub fn walk(grid: &Grid, path: &[[f64; 2]]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut visit = |segment: usize, p: [f64; 2]| {
        if let Some(t) = grid.tile_of(p[0], p[1])
            && out.last().is_none_or(|&(_, last)| last != t)
        {
            out.push((segment, t));
        }
    };
    if path.len() == 1 {
        visit(0, path[0]);
    }
    for (i, w) in path.windows(2).enumerate() {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let steps = (len / (grid.side / 8.0)).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let f = k as f64 / steps as f64;
            visit(i, [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
        }
    }
    out
}

/// The active tiles the path passes through, each once, in path order.
pub fn path_tiles(grid: &Grid, path: &[[f64; 2]]) -> Vec<usize> {
    let mut out: Vec<usize> = Vec::new();
    for (_, t) in walk(grid, path) {
        if grid.active[t] && !out.contains(&t) {
            out.push(t);
        }
    }
    out
}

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
    use crate::scenario::builtin;

    fn grid(cols: usize, rows: usize) -> Grid {
        let mut g = Grid::new(&builtin("free").expect("built-in"));
        (g.cols, g.rows, g.active) = (cols, rows, vec![true; cols * rows]);
        g
    }

    fn pose(b1: f32) -> Option<Angles> {
        let mut a = [0.0; crate::scenario::MAX_LINKS];
        a[0] = b1;
        Some(a)
    }

    #[test]
    fn a_seam_is_an_adjacent_pair_beyond_delta_and_nothing_else() {
        let g = grid(3, 2);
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

    #[test]
    fn crossings_name_the_segment_and_need_both_ways_round_a_corner() {
        let g = grid(3, 3);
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

    #[test]
    fn path_tiles_are_listed_once_in_path_order() {
        let g = grid(4, 1);
        let at = |c: f64| [g.x_min + c * g.side, g.y_min + 0.5 * g.side];
        let path = [at(3.5), at(0.5), at(2.5)];
        assert_eq!(path_tiles(&g, &path), vec![3, 2, 1, 0]);
    }
}
