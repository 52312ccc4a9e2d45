//! Smoothing (SPEC sections 6 and 6b) and the allowed boxes of refinement (SPEC section 7).
//!
//! Neighbouring tiles must get similar poses for the data to be a learnable function: a
//! sample survives only if it is compatible (every angle within delta) with the best
//! survivor of the tile the pass came from. The paper walks the start tile's row and then
//! every column ([`paper`]); that order compares poses across obstacles and gaps, so for
//! scenarios of any shape the pass grows over the 4-neighbour graph of active tiles instead
//! ([`graph`]), repairs a short tile by sampling inside its allowed box before moving on,
//! and starts a new component where no neighbour can fill a tile. [`start`] chooses the
//! start tile, [`seams`] finds where adjacent tiles disagree. Where the path's poses were
//! chosen first (the path stage, [`crate::path`]), a graph pass lays them as given
//! [`Link`]s and grows the area from them; near the path it prefers candidates whose motion
//! to their references is clear ([`crate::motion`]).

mod graph;
mod paper;
pub mod seams;
pub mod start;

use crate::motion::Motion;
use crate::progress::Progress;
use crate::scenario::{Grid, MAX_LINKS, Order};
use crate::tiles::Sample;

pub use seams::{Seam, seams};
pub use start::{Score, StartChoice, choose_start};

pub type Angles = [f32; MAX_LINKS];

/// A best pose with first angle `b1` and every other 0, for the tests of seams and
/// crossings.
#[cfg(test)]
pub(crate) fn first_angle(b1: f32) -> Option<Angles> {
    let mut a = [0.0; MAX_LINKS];
    a[0] = b1;
    Some(a)
}

/// Per joint [lo, hi]: the range a tile's samples were filtered with (SPEC 7's allowed
/// range), so refinement and repair sample exactly where survivors may lie.
pub type Bounds = [[f32; 2]; MAX_LINKS];

/// One tile of a chain of poses laid before the area grows (the path's, from [`crate::path`]):
/// the pass keeps `sample` as the tile's best row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link {
    /// The path segment (0-based) that enters the tile.
    pub segment: usize,
    pub tile: usize,
    /// The chosen candidate; None where the tile got none (a break with nothing drawn).
    pub sample: Option<Sample>,
    /// Which unbroken piece of the chain it belongs to, from 0.
    pub piece: u32,
}

/// What the pass did with a tile.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TilePass {
    Inactive,
    /// Never given a reference, or reached with nothing to filter and nothing repaired.
    Empty,
    /// Every sample deleted as incompatible with the reference.
    Emptied,
    Kept,
}

/// The knobs of one pass, fixed for the whole generation.
#[derive(Clone, Copy, Debug)]
pub struct Rules<'a> {
    pub grid: &'a Grid,
    pub n: usize,
    pub delta: f64,
    /// Rows per tile wanted: a tile with fewer survivors is short and repaired.
    pub keep: usize,
    /// Joint limits [lower, upper], radians.
    pub limits: &'a [[f32; 2]],
    pub order: Order,
    /// Active tiles the path passes through, in path order.
    pub path: &'a [usize],
    /// Repair samples per tile and reference at most (0: none).
    pub repair: u32,
    /// Active tiles within the arm's reach: repair is not tried elsewhere.
    pub reachable: &'a [bool],
    /// With obstacles: near the path, candidates clear of them and joinable to their
    /// references are preferred ([`motion`]).
    pub motion: Option<&'a Motion>,
    /// The tiles near the path, where that preference holds (empty: none).
    pub near_path: &'a [bool],
    /// Asks a pass to end early.
    pub stop: Stop<'a>,
}

#[cfg(test)]
impl<'a> Rules<'a> {
    /// A unit test's rules: 7 joints, delta 0.5, one row per tile, path first, no path, no
    /// repair, no motion preference; each test sets what it is about.
    pub(crate) fn for_test(grid: &'a Grid, limits: &'a [[f32; 2]]) -> Self {
        Rules {
            grid,
            n: 7,
            delta: 0.5,
            keep: 1,
            limits,
            order: Order::PathFirst,
            path: &[],
            repair: 0,
            reachable: &[],
            motion: None,
            near_path: &[],
            stop: Stop::default(),
        }
    }
}

/// The caller's wish to stop ([`Progress::cancelled`]), looked at once per tile: a pass that
/// sees it ends early and returns what it has, which its caller, looking at the same
/// progress after every pass, throws away. (A smoothing takes a second or more: Ctrl-C must
/// not wait for it.)
#[derive(Clone, Copy, Default)]
pub struct Stop<'a>(pub Option<&'a dyn Progress>);

impl Stop<'_> {
    pub fn now(&self) -> bool {
        self.0.is_some_and(|p| p.cancelled())
    }
}

impl std::fmt::Debug for Stop<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Stop(progress)"
        } else {
            "Stop(never)"
        })
    }
}

/// Samples more candidates for a short tile: feasible samples drawn inside `bounds` whose end
/// point lands in `tile`, near the poses `from` (the reference first, then the other rows of
/// its tile). The pass calls it; the generation stage owns the sampler.
pub trait Repair {
    type Error;
    /// At most `budget` samples drawn, stopping once `need` that `accept` takes have
    /// landed; returns those and how many were drawn.
    fn repair(
        &mut self,
        tile: usize,
        bounds: &Bounds,
        from: &[Angles],
        need: usize,
        budget: u32,
        accept: &dyn Fn(&Sample) -> bool,
    ) -> Result<(Vec<Sample>, u64), Self::Error>;
}

/// A repairer that finds nothing: the passes that only evaluate a start.
pub struct NoRepair;

impl Repair for NoRepair {
    type Error = std::convert::Infallible;
    fn repair(
        &mut self,
        _: usize,
        _: &Bounds,
        _: &[Angles],
        _: usize,
        _: u32,
        _: &dyn Fn(&Sample) -> bool,
    ) -> Result<(Vec<Sample>, u64), Self::Error> {
        Ok((Vec::new(), 0))
    }
}

#[derive(Clone, Debug)]
pub struct Smoothed {
    /// Survivors per tile, best first.
    pub tiles: Vec<Vec<Sample>>,
    /// The allowed range each tile was filtered with (None: never reached).
    pub bounds: Vec<Option<Bounds>>,
    /// The tile whose best survivor was the reference (a component's seed: itself).
    pub parent: Vec<Option<usize>>,
    /// Which component a tile with survivors belongs to; 0 grows from the start tile.
    pub component: Vec<Option<u32>>,
    pub pass: Vec<TilePass>,
    /// Repair samples drawn for each tile.
    pub repair_drawn: Vec<u64>,
    pub start: usize,
}

impl Smoothed {
    fn new(grid: &Grid, tiles: Vec<Vec<Sample>>, start: usize) -> Self {
        let len = grid.len();
        Self {
            tiles,
            bounds: vec![None; len],
            parent: vec![None; len],
            component: vec![None; len],
            pass: grid
                .active
                .iter()
                .map(|&a| {
                    if a {
                        TilePass::Empty
                    } else {
                        TilePass::Inactive
                    }
                })
                .collect(),
            repair_drawn: vec![0; len],
            start,
        }
    }

    pub fn survivors(&self) -> usize {
        self.tiles.iter().map(Vec::len).sum()
    }

    /// Survivors that were in the pools the pass was given (not drawn by its repair).
    pub fn pooled_survivors(&self) -> usize {
        self.tiles
            .iter()
            .flatten()
            .filter(|s| s.origin() != crate::tiles::Origin::Repaired)
            .count()
    }

    pub fn emptied(&self) -> Vec<usize> {
        (0..self.pass.len())
            .filter(|&t| self.pass[t] == TilePass::Emptied)
            .collect()
    }

    /// Components with at least one tile.
    pub fn components(&self) -> usize {
        self.component
            .iter()
            .flatten()
            .max()
            .map_or(0, |&k| k as usize + 1)
    }

    /// Each tile's best row (None: no rows): what seams and the path's crossings compare.
    pub fn best_rows(&self) -> Vec<Option<Angles>> {
        self.tiles
            .iter()
            .map(|t| t.first().map(|s| s.beta))
            .collect()
    }

    /// Whether each tile is active and holds `keep` rows.
    pub fn full(&self, grid: &Grid, keep: usize) -> Vec<bool> {
        (0..grid.len())
            .map(|t| grid.active[t] && self.tiles[t].len() >= keep)
            .collect()
    }

    pub fn repair_samples(&self) -> u64 {
        self.repair_drawn.iter().sum()
    }
}

/// Every angle within delta (compared in f64, as the independent checks do).
pub fn compatible(a: &[f32], b: &[f32], delta: f64) -> bool {
    a.iter()
        .zip(b)
        .all(|(x, y)| (*x as f64 - *y as f64).abs() <= delta)
}

/// Compatible with every reference.
fn compatible_all(s: &Sample, refs: &[Angles], n: usize, delta: f64) -> bool {
    refs.iter()
        .all(|r| compatible(&s.beta[..n], &r[..n], delta))
}

/// The range compatible with every reference: each angle within delta of each, clipped to
/// the joint limits. None where it is empty. With one reference it is SPEC 7's box.
pub fn bounds_of(refs: &[Angles], limits: &[[f32; 2]], delta: f64) -> Option<Bounds> {
    let mut b = [[0.0f32; 2]; MAX_LINKS];
    for (i, &[lower, upper]) in limits.iter().enumerate() {
        let lo = refs
            .iter()
            .map(|r| r[i] as f64 - delta)
            .fold(lower as f64, f64::max) as f32;
        let hi = refs
            .iter()
            .map(|r| r[i] as f64 + delta)
            .fold(upper as f64, f64::min) as f32;
        if lo > hi {
            return None;
        }
        b[i] = [lo, hi];
    }
    Some(b)
}

/// Where a pass starts: a tile, and the pose its samples must be compatible with (None: the
/// tile's own best, as in the paper).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartPose {
    pub tile: usize,
    pub pose: Option<Angles>,
}

impl StartPose {
    fn reference(&self, pools: &[Vec<Sample>]) -> Angles {
        self.pose.unwrap_or(pools[self.tile][0].beta)
    }
}

/// Smooths `pools` (per tile, best first) from `start` in the order the rules name, or from
/// the `chain` of poses laid first where one was chosen (graph orders only). `None` if the
/// start tile holds no sample.
pub fn smooth<R: Repair>(
    rules: &Rules,
    pools: Vec<Vec<Sample>>,
    start: StartPose,
    chain: Option<&[Link]>,
    repair: &mut R,
) -> Result<Option<Smoothed>, R::Error> {
    if pools[start.tile].is_empty() && chain.is_none() {
        return Ok(None);
    }
    match rules.order {
        Order::Paper => paper::smooth(rules, pools, start, repair).map(Some),
        Order::PathFirst | Order::BreadthFirst => {
            graph::smooth(rules, pools, start, chain, repair).map(Some)
        }
    }
}

/// What a pass owns while it runs, whatever its order: every tile's candidates (its pool,
/// best first, plus what repair added), the result so far, and the repairer.
struct Pass<'a, 'r, R> {
    rules: &'a Rules<'a>,
    candidates: Vec<Vec<Sample>>,
    out: Smoothed,
    repair: &'r mut R,
}

impl<'a, 'r, R: Repair> Pass<'a, 'r, R> {
    fn new(rules: &'a Rules<'a>, pools: Vec<Vec<Sample>>, start: usize, repair: &'r mut R) -> Self {
        let tiles = vec![Vec::new(); rules.grid.len()];
        Self {
            out: Smoothed::new(rules.grid, tiles, start),
            rules,
            candidates: pools,
            repair,
        }
    }

    /// Keeps tile t's samples compatible with every reference (and, with `motion`, clear and
    /// joinable to each), best first; tops a short tile up by repair inside the references'
    /// common range, near `seeds`. Returns the survivors and that range.
    fn filter(
        &mut self,
        t: usize,
        refs: &[Angles],
        seeds: &[Angles],
        motion: Option<&Motion>,
    ) -> Result<(Vec<Sample>, Option<Bounds>), R::Error> {
        let rules = self.rules;
        let (n, delta) = (rules.n, rules.delta);
        let refs_n: Vec<&[f32]> = refs.iter().map(|r| &r[..n]).collect();
        let joined = motion.map(|m| m.references(&refs_n));
        let accept = |s: &Sample| {
            compatible_all(s, refs, n, delta)
                && motion
                    .zip(joined.as_ref())
                    .is_none_or(|(m, j)| m.accepts(&s.beta[..n], j))
        };
        let keep =
            |c: &[Sample]| -> Vec<Sample> { c.iter().filter(|s| accept(s)).copied().collect() };
        let bounds = bounds_of(refs, rules.limits, delta);
        let candidates = &mut self.candidates[t];
        let mut survivors = keep(candidates);
        if survivors.len() < rules.keep
            && rules.repair > 0
            && rules.reachable[t]
            && let Some(b) = &bounds
        {
            let need = rules.keep - survivors.len();
            let (new, d) = self
                .repair
                .repair(t, b, seeds, need, rules.repair, &accept)?;
            self.out.repair_drawn[t] += d;
            if !new.is_empty() {
                candidates.extend(new);
                candidates.sort_unstable_by(Sample::rank);
                survivors = keep(candidates);
            }
        }
        Ok((survivors, bounds))
    }
}

/// The angles of the first `keep` samples: where repair aims from.
fn seeds(samples: &[Sample], keep: usize) -> Vec<Angles> {
    samples.iter().take(keep).map(|s| s.beta).collect()
}

/// Active neighbours of a tile (4 in the plane) or a voxel (6, through its faces).
fn neighbours(grid: &Grid, t: usize) -> impl Iterator<Item = usize> + '_ {
    grid.neighbours(t).filter(|&u| grid.active[u])
}
