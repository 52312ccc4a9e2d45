//! Smoothing (SPEC section 6) and the allowed boxes of refinement (SPEC section 7).
//!
//! Neighbouring tiles must get similar poses for the data to be a learnable function: a
//! sample survives only if it is compatible (every angle within delta) with the best
//! survivor of the tile processed just before, walking out from the start tile along its
//! row and then up and down every column.

use crate::sampling::JointBox;
use crate::scenario::{Grid, MAX_LINKS};
use crate::tiles::Sample;

pub type Angles = [f32; MAX_LINKS];

/// What the pass did with a tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TilePass {
    Inactive,
    /// Reached, but it held no sample to filter.
    Empty,
    /// Every sample deleted as incompatible with the reference.
    Emptied,
    Kept,
}

#[derive(Clone, Debug)]
pub struct Smoothed {
    /// Survivors per tile, best first.
    pub tiles: Vec<Vec<Sample>>,
    /// The reference each tile was compared with (the start tile: its own best).
    pub reference: Vec<Option<Angles>>,
    pub pass: Vec<TilePass>,
}

impl Smoothed {
    pub fn survivors(&self) -> usize {
        self.tiles.iter().map(Vec::len).sum()
    }

    pub fn emptied(&self) -> Vec<usize> {
        (0..self.pass.len())
            .filter(|&t| self.pass[t] == TilePass::Emptied)
            .collect()
    }
}

/// Every angle within delta (compared in f64, as the independent checks do).
pub fn compatible(a: &[f32], b: &[f32], delta: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (*x as f64 - *y as f64).abs() <= delta)
}

/// Smooths `pools` (per tile, best first). `None` if the start tile holds no sample.
pub fn smooth(
    grid: &Grid,
    mut pools: Vec<Vec<Sample>>,
    n: usize,
    delta: f64,
    start: usize,
) -> Option<Smoothed> {
    let ref0 = pools[start].first()?.beta;
    let len = grid.len();
    let mut reference = vec![None; len];
    let mut pass: Vec<TilePass> = grid
        .active
        .iter()
        .map(|&a| {
            if a {
                TilePass::Empty
            } else {
                TilePass::Inactive
            }
        })
        .collect();

    // Filters tile t against `r`; returns the new reference if the tile kept anything.
    let mut process = |t: usize, r: Angles, pools: &mut Vec<Vec<Sample>>| -> Option<Angles> {
        if !grid.active[t] {
            return None;
        }
        reference[t] = Some(r);
        if pools[t].is_empty() {
            return None;
        }
        pools[t].retain(|s| compatible(&s.beta[..n], &r[..n], delta));
        match pools[t].first() {
            Some(best) => {
                pass[t] = TilePass::Kept;
                Some(best.beta)
            }
            None => {
                pass[t] = TilePass::Emptied;
                None
            }
        }
    };

    let (c0, r0) = grid.col_row(start);
    process(start, ref0, &mut pools);
    let mut row_ref = vec![ref0; grid.cols];
    let mut cur = ref0;
    for c in (0..c0).rev() {
        cur = process(grid.index(c, r0), cur, &mut pools).unwrap_or(cur);
        row_ref[c] = cur;
    }
    cur = ref0;
    for c in c0 + 1..grid.cols {
        cur = process(grid.index(c, r0), cur, &mut pools).unwrap_or(cur);
        row_ref[c] = cur;
    }
    for (c, &start_ref) in row_ref.iter().enumerate() {
        cur = start_ref;
        for r in r0 + 1..grid.rows {
            cur = process(grid.index(c, r), cur, &mut pools).unwrap_or(cur);
        }
        cur = start_ref;
        for r in (0..r0).rev() {
            cur = process(grid.index(c, r), cur, &mut pools).unwrap_or(cur);
        }
    }
    Some(Smoothed {
        tiles: pools,
        reference,
        pass,
    })
}

/// The allowed box of every tile with a reference: each angle within delta of it, clipped to
/// the joint limits. Tiles without one get an empty box (lo > hi), so F6 rejects everything.
pub fn allowed_boxes(reference: &[Option<Angles>], limits: &[f32], delta: f64) -> Vec<JointBox> {
    let n = limits.len();
    let mut boxes = Vec::with_capacity(reference.len() * n);
    for r in reference {
        for i in 0..n {
            boxes.push(match r {
                Some(r) => {
                    let lo = (r[i] as f64 - delta).max(-limits[i] as f64) as f32;
                    let hi = (r[i] as f64 + delta).min(limits[i] as f64) as f32;
                    [(lo + hi) / 2.0, (hi - lo) / 2.0, lo, hi]
                }
                None => [0.0, 0.0, 1.0, -1.0],
            });
        }
    }
    boxes
}
