//! The path walked over the grid: the tiles it passes through, in path order, with the
//! segment that enters each; the chain's order of tiles; and the tiles near the path, where
//! the network's poses are what the path gets.

use crate::scenario::Grid;

/// Tiles within this many (Chebyshev distance in columns and rows) of a tile the path
/// passes through are "near the path": the network's poses there are what the path gets.
/// Measured with `run` on every built-in: 1 left a non-joinable step beside wrap's path
/// and mid-obstacle with a pose through its obstacle, 2 neither.
pub const NEAR_PATH: usize = 2;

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

/// The tiles of the chain, in path order: the active tiles the path's walk passes through,
/// each once, with a corner tile between two that meet only at a corner (so every pair
/// the path crosses from one to the next is 4-adjacent or compared through that corner).
pub fn steps(grid: &Grid, path: &[[f64; 2]]) -> Vec<(usize, usize)> {
    let mut out: Vec<(usize, usize)> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (segment, t) in walk(grid, path) {
        if !grid.active[t] || seen.contains(&t) {
            continue;
        }
        if let Some(&(_, prev)) = out.last() {
            let ((c0, r0), (c1, r1)) = (grid.col_row(prev), grid.col_row(t));
            if c0 != c1 && r0 != r1 && c0.abs_diff(c1) == 1 && r0.abs_diff(r1) == 1 {
                let corner = [grid.index(c0, r1), grid.index(c1, r0)]
                    .into_iter()
                    .find(|&m| grid.active[m] && !seen.contains(&m));
                if let Some(m) = corner {
                    seen.insert(m);
                    out.push((segment, m));
                }
            }
        }
        seen.insert(t);
        out.push((segment, t));
    }
    out
}

/// Whether each tile of `grid` is within [`NEAR_PATH`] of one of `path_tiles`.
pub fn near_path(grid: &Grid, path_tiles: &[usize]) -> Vec<bool> {
    let on: Vec<(usize, usize)> = path_tiles.iter().map(|&t| grid.col_row(t)).collect();
    (0..grid.len())
        .map(|t| {
            let (c, r) = grid.col_row(t);
            on.iter()
                .any(|&(pc, pr)| c.abs_diff(pc).max(r.abs_diff(pr)) <= NEAR_PATH)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_tiles_are_listed_once_in_path_order() {
        let g = Grid::for_test(4, 1);
        let at = |c: f64| [g.x_min + c * g.side, g.y_min + 0.5 * g.side];
        let path = [at(3.5), at(0.5), at(2.5)];
        assert_eq!(path_tiles(&g, &path), vec![3, 2, 1, 0]);
    }

    #[test]
    fn near_path_is_a_chebyshev_band_round_the_path_tiles() {
        let grid = Grid::for_test(20, 10);
        let t = grid.index(10, 5);
        let near = near_path(&grid, &[t]);
        for tile in 0..grid.len() {
            let (c, r) = grid.col_row(tile);
            let want = c.abs_diff(10) <= NEAR_PATH && r.abs_diff(5) <= NEAR_PATH;
            assert_eq!(near[tile], want, "tile ({c}, {r})");
        }
    }
}
