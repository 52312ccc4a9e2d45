//! The paper's pass (SPEC 6): from the start tile along its row, then up and down every
//! column from the reference that column's tile had after the row pass. Inactive and
//! emptied tiles are skipped: the reference stays the last non-empty processed tile.

use super::{Angles, Pass, Repair, Rules, Smoothed, StartPose, TilePass, seeds};
use crate::tiles::Sample;

/// The reference: the best survivor of a tile, and which tile.
type Reference = (Angles, usize);

pub(super) fn smooth<R: Repair>(
    rules: &Rules,
    pools: Vec<Vec<Sample>>,
    start: StartPose,
    repair: &mut R,
) -> Result<Smoothed, R::Error> {
    let grid = rules.grid;
    let ref0 = (start.reference(&pools), start.tile);
    let start = start.tile;
    let mut p = Pass::new(rules, pools, start, repair);
    let (c0, r0) = grid.col_row(start);
    p.process(start, ref0)?;
    let mut row_ref = vec![ref0; grid.cols];
    let mut cur = ref0;
    for c in (0..c0).rev() {
        cur = p.process(grid.index(c, r0), cur)?.unwrap_or(cur);
        row_ref[c] = cur;
    }
    cur = ref0;
    for c in c0 + 1..grid.cols {
        cur = p.process(grid.index(c, r0), cur)?.unwrap_or(cur);
        row_ref[c] = cur;
    }
    for (c, &start_ref) in row_ref.iter().enumerate() {
        cur = start_ref;
        for r in r0 + 1..grid.rows {
            cur = p.process(grid.index(c, r), cur)?.unwrap_or(cur);
        }
        cur = start_ref;
        for r in (0..r0).rev() {
            cur = p.process(grid.index(c, r), cur)?.unwrap_or(cur);
        }
    }
    Ok(p.out)
}

impl<R: Repair> Pass<'_, '_, R> {
    /// Filters tile t against `r` (repairing it if short); the new reference if the tile
    /// kept anything.
    fn process(&mut self, t: usize, r: Reference) -> Result<Option<Reference>, R::Error> {
        if !self.rules.grid.active[t] {
            return Ok(None);
        }
        // The reference tile's rows (the start tile, processed first: its pool).
        let from = match &self.out.tiles[r.1] {
            rows if !rows.is_empty() => seeds(rows, self.rules.keep),
            _ => seeds(&self.candidates[r.1], self.rules.keep),
        };
        let (survivors, bounds) = self.filter(t, &[r.0], &from, None)?;
        let o = &mut self.out;
        o.bounds[t] = bounds;
        o.parent[t] = Some(r.1);
        if self.candidates[t].is_empty() {
            return Ok(None);
        }
        let next = survivors.first().map(|best| (best.beta, t));
        o.pass[t] = if next.is_some() {
            o.component[t] = Some(0);
            TilePass::Kept
        } else {
            TilePass::Emptied
        };
        o.tiles[t] = survivors;
        Ok(next)
    }
}
