//! Smoothing over the 4-neighbour graph of active tiles (SPEC 6b). A tile is compared only
//! with tiles already filled beside it, never across an obstacle or a gap: its samples must be
//! compatible with the best row of the neighbour the pass came from (its parent) and, where
//! possible, with those of its other filled neighbours in the same component, so adjacent
//! tiles agree and not only parent and child. A short tile is repaired before the pass moves
//! on; one that no neighbour can fill waits, and if none ever can it seeds a new component
//! from its own best sample once the current component has grown as far as it can.

use super::{Angles, Link, Pass, Repair, Rules, Smoothed, StartPose, TilePass, neighbours, seeds};
use crate::motion::Motion;
use crate::scenario::{Grid, Order};
use crate::tiles::Sample;
use std::cmp::Reverse;
use std::collections::{BTreeSet, BinaryHeap, VecDeque};

/// Priority of a tile in the pass, lower first; ties go in the order tiles were reached.
pub(super) type Key = (u8, u32);

/// Path-first: the path's tiles before all others, then by hops from the path. Breadth-first:
/// by hops from the start.
pub(super) fn keys(rules: &Rules, start: usize) -> Vec<Key> {
    let grid = rules.grid;
    match rules.order {
        Order::PathFirst => {
            let hops = hops_from(grid, rules.path);
            let mut k: Vec<Key> = hops.iter().map(|&h| (1, h)).collect();
            for &t in rules.path {
                k[t] = (0, 0);
            }
            k
        }
        _ => hops_from(grid, &[start]).iter().map(|&h| (1, h)).collect(),
    }
}

/// Breadth-first hop counts over active tiles from `sources` (u32::MAX: not reachable).
fn hops_from(grid: &Grid, sources: &[usize]) -> Vec<u32> {
    let mut hops = vec![u32::MAX; grid.len()];
    let mut queue = VecDeque::new();
    for &s in sources {
        if grid.active[s] && hops[s] == u32::MAX {
            hops[s] = 0;
            queue.push_back(s);
        }
    }
    while let Some(t) = queue.pop_front() {
        for u in neighbours(grid, t) {
            if hops[u] == u32::MAX {
                hops[u] = hops[t] + 1;
                queue.push_back(u);
            }
        }
    }
    hops
}

/// Grows from `seeds` over unfilled active tiles in key order. `attempt(t, parent, filled)`
/// tries to fill t from a filled neighbour; a tile that fails is tried again from each
/// neighbour filled later.
pub(super) fn grow<E>(
    grid: &Grid,
    keys: &[Key],
    seeds: &[usize],
    filled: &mut [bool],
    mut attempt: impl FnMut(usize, usize, &[bool]) -> Result<bool, E>,
) -> Result<(), E> {
    let mut heap = BinaryHeap::new();
    let mut seq = 0u64;
    let mut reach = |heap: &mut BinaryHeap<_>, t: usize, filled: &[bool]| {
        for u in neighbours(grid, t) {
            if !filled[u] {
                heap.push(Reverse((keys[u], seq, u, t)));
                seq += 1;
            }
        }
    };
    for &seed in seeds {
        reach(&mut heap, seed, filled);
    }
    while let Some(Reverse((_, _, t, parent))) = heap.pop() {
        if filled[t] {
            continue;
        }
        if attempt(t, parent, filled)? {
            filled[t] = true;
            reach(&mut heap, t, filled);
        }
    }
    Ok(())
}

/// With a chain, its tiles are laid first (each piece a component) and growth starts from
/// all of them; without, from the start tile. Tiles no growth reaches seed components of
/// their own.
pub(super) fn smooth<R: Repair>(
    rules: &Rules,
    pools: Vec<Vec<Sample>>,
    start: StartPose,
    chain: Option<&[Link]>,
    repair: &mut R,
) -> Result<Smoothed, R::Error> {
    let grid = rules.grid;
    let (start, pose) = (start.tile, start.pose);
    let keys = keys(rules, start);
    let mut p = Pass::new(rules, pools, start, repair);
    let mut filled = vec![false; grid.len()];
    // The tiles that may seed the next component, by (key, tile): kept up to date from the
    // tiles each growth attempted, so that finding the next seed costs no scan of the grid
    // (a scan per component made 450 000 tiles take minutes).
    let mut open: BTreeSet<(Key, usize)> = (0..grid.len())
        .filter(|&t| grid.active[t] && !p.candidates[t].is_empty())
        .map(|t| (keys[t], t))
        .collect();
    let (mut seeds, mut component) = match chain {
        Some(c) => p.lay(c)?,
        None => {
            let first = pose.unwrap_or(p.candidates[start][0].beta);
            p.seed(start, first, 0)?;
            if let Some(given) = pose {
                p.put_first(start, given);
            }
            (vec![start], 1)
        }
    };
    loop {
        if rules.stop.now() {
            break;
        }
        for &s in &seeds {
            filled[s] = true;
            open.remove(&(keys[s], s));
        }
        let mut attempted = Vec::new();
        grow(grid, &keys, &seeds, &mut filled, |t, parent, filled| {
            attempted.push(t);
            p.attempt(t, parent, filled)
        })?;
        for t in attempted {
            // Repair may have given an unfilled tile its first candidates.
            if filled[t] || p.candidates[t].is_empty() {
                open.remove(&(keys[t], t));
            } else {
                open.insert((keys[t], t));
            }
        }
        let Some(&(_, s)) = open.first() else { break };
        let own = p.candidates[s][0].beta;
        p.seed(s, own, component)?;
        component += 1;
        seeds = vec![s];
    }
    Ok(p.out)
}

impl<R: Repair> Pass<'_, '_, R> {
    fn best(&self, t: usize) -> Angles {
        self.out.tiles[t][0].beta
    }

    /// A component's first tile: filtered against `pose` (its own best, or the start's).
    fn seed(&mut self, s: usize, pose: Angles, component: u32) -> Result<(), R::Error> {
        let mut from = vec![pose];
        from.extend(seeds(&self.candidates[s], self.rules.keep));
        self.fill(s, &[pose], &from, true, None)?;
        self.out.parent[s] = Some(s);
        self.out.component[s] = Some(component);
        self.out.pass[s] = TilePass::Kept;
        Ok(())
    }

    /// A start's own pose (a given start's, from the path's chain) as its tile's best row,
    /// where it is one of the rows.
    fn put_first(&mut self, t: usize, pose: Angles) {
        let rows = &mut self.out.tiles[t];
        if let Some(i) = rows.iter().position(|r| r.beta == pose) {
            rows[..=i].rotate_right(1);
        }
    }

    /// Lays the chain's tiles: each keeps its chosen pose as its best row, the rest of its
    /// rows compatible with it and its predecessor's pose (its reference) and, where enough
    /// are, its successor's. A piece's first tile, or one whose predecessor is not a
    /// 4-neighbour, seeds a component. Returns the tiles laid and the components made.
    fn lay(&mut self, links: &[Link]) -> Result<(Vec<usize>, u32), R::Error> {
        let grid = self.rules.grid;
        let mut laid = Vec::new();
        let mut component = 0;
        for (j, l) in links.iter().enumerate() {
            let Some(sample) = l.sample else { continue };
            let same = |k: usize| {
                let o = &links[k];
                (o.piece == l.piece).then_some(o.sample).flatten()
            };
            let adjacent = |k: usize| grid.neighbours(links[k].tile).any(|u| u == l.tile);
            let before = j.checked_sub(1).filter(|&k| adjacent(k)).and_then(same);
            let after = (j + 1 < links.len()).then(|| same(j + 1)).flatten();
            if before.is_none() && !laid.is_empty() {
                component += 1;
            }
            let mut refs = vec![sample.beta];
            refs.extend(before.map(|s| s.beta));
            let required = refs.len();
            refs.extend(after.map(|s| s.beta));
            self.fill_chain(l.tile, sample, &refs, required)?;
            self.out.parent[l.tile] = Some(before.map_or(l.tile, |_| links[j - 1].tile));
            self.out.component[l.tile] = Some(component);
            self.out.pass[l.tile] = TilePass::Kept;
            laid.push(l.tile);
        }
        Ok((laid, component + 1))
    }

    /// A chain tile: filtered against `refs` (its pose first), falling back to the first
    /// `required` of them where all leave fewer than `keep` rows; its pose first whatever
    /// the pool holds.
    fn fill_chain(
        &mut self,
        t: usize,
        sample: Sample,
        refs: &[Angles],
        required: usize,
    ) -> Result<(), R::Error> {
        let mut from = vec![sample.beta];
        from.extend(seeds(&self.candidates[t], self.rules.keep));
        let (mut survivors, mut bounds) = self.filter(t, refs, &from, None)?;
        if survivors.len() < self.rules.keep && refs.len() > required {
            (survivors, bounds) = self.filter(t, &refs[..required], &from, None)?;
        }
        survivors.retain(|s| (s.stream, s.index) != (sample.stream, sample.index));
        survivors.insert(0, sample);
        self.out.bounds[t] = bounds;
        self.out.tiles[t] = survivors;
        Ok(())
    }

    /// Fills t from `parent` and its other filled neighbours of the same component; failing
    /// that, from `parent` alone. Near the path, both first with candidates clear of the
    /// obstacles and joinable to those references, then with delta alone. True if t reached
    /// `keep` rows.
    fn attempt(&mut self, t: usize, parent: usize, filled: &[bool]) -> Result<bool, R::Error> {
        if self.rules.stop.now() {
            return Ok(false);
        }
        let component = self.out.component[parent];
        let others: Vec<usize> = neighbours(self.rules.grid, t)
            .filter(|&q| q != parent && filled[q] && self.out.component[q] == component)
            .collect();
        let mut refs = vec![self.best(parent)];
        refs.extend(others.iter().map(|&q| self.best(q)));
        let from = seeds(&self.out.tiles[parent], self.rules.keep);
        let near = self.rules.near_path.get(t) == Some(&true);
        let strict = self.rules.motion.filter(|_| near);
        let modes: &[Option<&Motion>] = if strict.is_some() {
            &[strict, None]
        } else {
            &[None]
        };
        let mut ok = false;
        for &motion in modes {
            ok = self.fill(t, &refs, &from, false, motion)?
                || (refs.len() > 1 && self.fill(t, &refs[..1], &from, false, motion)?);
            if ok {
                break;
            }
        }
        if ok {
            self.out.parent[t] = Some(parent);
            self.out.component[t] = component;
            self.out.pass[t] = TilePass::Kept;
        }
        Ok(ok)
    }

    /// Filters (and repairs) t against `refs` (with `motion`, as [`Pass::filter`]); keeps the
    /// result if it reached `keep` rows or if `always` (a seed keeps what its own best leaves
    /// it).
    fn fill(
        &mut self,
        t: usize,
        refs: &[Angles],
        from: &[Angles],
        always: bool,
        motion: Option<&Motion>,
    ) -> Result<bool, R::Error> {
        let (survivors, bounds) = self.filter(t, refs, from, motion)?;
        let ok = survivors.len() >= self.rules.keep;
        if ok || always {
            self.out.bounds[t] = bounds;
            self.out.tiles[t] = survivors;
        }
        Ok(ok)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid_with(cols: usize, rows: usize, active: Vec<bool>) -> Grid {
        Grid {
            active,
            ..Grid::for_test(cols, rows)
        }
    }

    /// Tiles reachable from `start` through active 4-neighbours, by flood fill.
    fn flood(grid: &Grid, start: usize) -> Vec<bool> {
        let mut seen = vec![false; grid.len()];
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(t) = stack.pop() {
            let (c, r) = grid.col_row(t);
            let mut near = Vec::new();
            if c > 0 {
                near.push(t - 1);
            }
            if c + 1 < grid.cols {
                near.push(t + 1);
            }
            if r > 0 {
                near.push(t - grid.cols);
            }
            if r + 1 < grid.rows {
                near.push(t + grid.cols);
            }
            for u in near {
                if grid.active[u] && !seen[u] {
                    seen[u] = true;
                    stack.push(u);
                }
            }
        }
        seen
    }

    proptest! {
        /// The growth reaches exactly the active tiles connected to the start, each from a
        /// 4-neighbour filled before it, whatever the order's keys.
        #[test]
        fn grow_visits_every_connected_active_tile(
            cols in 1usize..12,
            rows in 1usize..12,
            bits in proptest::collection::vec(any::<bool>(), 144),
            start_pick in 0usize..144,
            breadth in any::<bool>(),
        ) {
            let active: Vec<bool> = bits[..cols * rows].to_vec();
            let Some(start) = (0..cols * rows).cycle().skip(start_pick % (cols * rows)).take(cols * rows).find(|&t| active[t]) else {
                return Ok(());
            };
            let grid = grid_with(cols, rows, active);
            let path: Vec<usize> = (0..grid.len()).filter(|&t| grid.active[t] && t % 3 == 0).collect();
            let limits = [[-1.0f32, 1.0]; 7];
            let rules = Rules {
                order: if breadth { Order::BreadthFirst } else { Order::PathFirst },
                path: &path,
                ..Rules::for_test(&grid, &limits)
            };
            let keys = keys(&rules, start);
            let mut filled = vec![false; grid.len()];
            filled[start] = true;
            let mut order = vec![start];
            grow::<()>(&grid, &keys, &[start], &mut filled, |t, parent, filled| {
                assert!(filled[parent], "attempted from an unfilled parent");
                let (a, b) = (grid.col_row(t), grid.col_row(parent));
                assert_eq!(a.0.abs_diff(b.0) + a.1.abs_diff(b.1), 1, "parent not a 4-neighbour");
                assert!(!filled[t] && grid.active[t]);
                order.push(t);
                Ok(true)
            }).expect("every attempt succeeds");
            prop_assert_eq!(filled, flood(&grid, start));
            let mut sorted = order.clone();
            sorted.sort_unstable();
            sorted.dedup();
            prop_assert_eq!(sorted.len(), order.len(), "a tile filled twice");
        }
    }

    /// Path-first fills the path's tiles before any other tile they are not cut off from.
    #[test]
    fn path_first_fills_the_path_before_the_rest() {
        let grid = grid_with(6, 4, vec![true; 24]);
        let path = vec![0, 1, 2, 3, 9, 15];
        let limits = [[-1.0f32, 1.0]; 7];
        let rules = Rules {
            path: &path,
            ..Rules::for_test(&grid, &limits)
        };
        let keys = keys(&rules, 0);
        let mut filled = vec![false; grid.len()];
        filled[0] = true;
        let mut order = vec![0];
        grow::<()>(&grid, &keys, &[0], &mut filled, |t, _, _| {
            order.push(t);
            Ok(true)
        })
        .unwrap();
        assert_eq!(&order[..path.len()], &path[..]);
        assert_eq!(order.len(), 24);
    }
}
