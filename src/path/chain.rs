//! The path's poses chosen jointly (issue 20, SPEC 6c): one candidate per tile the path
//! passes through, consecutive candidates compatible (every angle within delta) and, with
//! obstacles, the straight motion between them clear ([`Motion::passes`]), keeping to the
//! automatic start's family where it can, then summed fitness highest. Growth one tile at a
//! time never looks back, so a family that cannot continue ends in a seam on the path; a
//! Viterbi pass over the tiles' best candidates keeps every family alive until one of them
//! reaches the end. Where none continues, the tile is repaired around the best surviving
//! poses before the chain is cut; a cut (a break) is reported with the segment and what was
//! drawn there. The motion rule matters where the path wraps an obstacle: on `wrap` the
//! family that reaches the path's end and the one that reaches its start differ by a turn
//! round the pentagon, so any step from one to the other, however close in angles, cuts it;
//! with the rule the chain keeps to the one family that follows the whole path, which
//! [`super::lift`] then lifts off the pentagon.

use super::walk::steps;
use crate::motion::Motion;
use crate::smoothing::{Angles, Link, Repair, Rules, bounds_of, compatible};
use crate::tiles::{Sample, put_ahead};
use rayon::prelude::*;

/// Candidates per tile the pass compares at most, best first. The whole pool is needed: with
/// the best 512 of 5000 by fitness, one family filled them all and the chain broke on wrap
/// and two-obstacles, where the whole pool carries it through; and so are what repair and
/// the lift's walks add to it.
const CHAIN_WIDTH: usize = 16384;

/// Surviving poses a dead step is repaired around, before the chain is cut: the best, then
/// each next best that is not compatible with one already tried (another family).
const REPAIR_AROUND: usize = 8;

/// Where the chain had to be cut: no candidate of `tile`, pooled or repaired, continues any
/// pose that reached the tile before it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Break {
    pub segment: usize,
    pub tile: usize,
    /// Candidates the tile held when the pass reached it.
    pub candidates: usize,
    /// Repair samples drawn there around the poses before it, and how many landed feasible.
    pub drawn: u64,
    pub found: usize,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct Chain {
    pub links: Vec<Link>,
    pub breaks: Vec<Break>,
    /// Repair samples drawn by the pass.
    pub drawn: u64,
}

impl Chain {
    /// The first tile with a pose: where the smoothing starts.
    pub fn first(&self) -> Option<(usize, Sample)> {
        self.links
            .iter()
            .find_map(|l| l.sample.map(|s| (l.tile, s)))
    }

    /// The pose the chain chose in `tile` (its first visit), if the path passes through it
    /// and the tile got one.
    pub fn pose_in(&self, tile: usize) -> Option<Sample> {
        self.links
            .iter()
            .find(|l| l.tile == tile)
            .and_then(|l| l.sample)
    }
}

/// A chain's worth so far: path tiles where it keeps to the preferred family, then summed
/// fitness. Compared in that order, and additive in both, so Viterbi's principle holds.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Score {
    family: u32,
    fitness: f64,
}

impl Score {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.family
            .cmp(&o.family)
            .then(self.fitness.total_cmp(&o.fitness))
    }

    fn plus(self, o: Score) -> Score {
        Score {
            family: self.family + o.family,
            fitness: self.fitness + o.fitness,
        }
    }
}

/// One step's states: candidate, best score of a chain ending there, and the index of its
/// predecessor in the step before (None: the piece starts here).
struct Step {
    samples: Vec<Sample>,
    score: Vec<Option<Score>>,
    back: Vec<Option<usize>>,
}

impl Step {
    fn alive(&self) -> bool {
        self.score.iter().any(Option::is_some)
    }

    /// Indices of the living states, best score first (ties: the lower index).
    fn best_living(&self, k: usize) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.samples.len())
            .filter(|&i| self.score[i].is_some())
            .collect();
        idx.sort_by(|&a, &b| {
            let (sa, sb) = (self.score[a].unwrap(), self.score[b].unwrap());
            sb.cmp(&sa).then(a.cmp(&b))
        });
        idx.truncate(k);
        idx
    }
}

/// What a candidate adds to a chain: 1 if it is compatible with the tile's preferred pose,
/// and its fitness.
fn worth(s: &Sample, prefer: Option<&Angles>, n: usize, delta: f64) -> Score {
    Score {
        family: prefer.is_some_and(|p| compatible(&s.beta[..n], &p[..n], delta)) as u32,
        fitness: s.fitness as f64,
    }
}

/// The top `CHAIN_WIDTH` candidates of a pool (best first).
fn candidates(pool: &[Sample]) -> Vec<Sample> {
    pool.iter().take(CHAIN_WIDTH).copied().collect()
}

/// A first step of a piece: every candidate starts a chain with its own worth.
fn opening(samples: Vec<Sample>, prefer: Option<&Angles>, n: usize, delta: f64) -> Step {
    Step {
        score: samples
            .iter()
            .map(|s| Some(worth(s, prefer, n, delta)))
            .collect(),
        back: vec![None; samples.len()],
        samples,
    }
}

/// Each candidate's best living predecessor it is compatible with and, with `motion`, whose
/// straight motion to it passes (ties: the lower index). Only the predecessors within
/// delta of it in the first angle are looked at, best first ([`Near`]).
fn advance(
    prev: &Step,
    samples: Vec<Sample>,
    prefer: Option<&Angles>,
    n: usize,
    delta: f64,
    motion: Option<&Motion>,
) -> Step {
    let near = Near::new(prev, n, delta);
    let best: Vec<Option<(Score, usize)>> = samples
        .par_iter()
        .map(|s| {
            let passes = |i: usize| {
                motion.is_none_or(|m| m.passes(&s.beta[..n], &prev.samples[i].beta[..n]))
            };
            // The motion check costs nine poses: the best alone, nearly always; in order else.
            let first = near.best(&s.beta[..n])?;
            if passes(first.1) {
                return Some(first);
            }
            let mut within: Vec<(Score, usize)> = near.all(&s.beta[..n]).collect();
            within.sort_by(better);
            within.into_iter().skip(1).find(|&(_, i)| passes(i))
        })
        .collect();
    Step {
        score: best
            .iter()
            .zip(&samples)
            .map(|(b, s)| b.map(|(score, _)| score.plus(worth(s, prefer, n, delta))))
            .collect(),
        back: best.iter().map(|b| b.map(|(_, i)| i)).collect(),
        samples,
    }
}

/// Predecessors in the order a chain prefers them: the higher score, then the lower index.
fn better(a: &(Score, usize), b: &(Score, usize)) -> std::cmp::Ordering {
    b.0.cmp(&a.0).then(a.1.cmp(&b.1))
}

/// The living predecessors of a step by the cell of width delta their first angle falls
/// in, best first within a cell, with their angles side by side in that order. A
/// compatible pose lies in the cell of its own first angle or one of the two beside it, and
/// the first compatible one met in a cell is that cell's best: most candidates stop after a
/// few looks, and none looks beyond three cells.
struct Near {
    /// (cell of the first angle, score, index in the step), sorted.
    keys: Vec<(i64, Score, usize)>,
    angles: Vec<f32>,
    n: usize,
    delta: f64,
    /// The cell width: delta widened by a hair (`compatible` decides; a cell only has to
    /// hold every match).
    width: f64,
}

impl Near {
    fn new(prev: &Step, n: usize, delta: f64) -> Self {
        let width = delta + 1e-9;
        let mut keys: Vec<(i64, Score, usize)> = (0..prev.samples.len())
            .filter_map(|i| {
                let score = prev.score[i]?;
                Some((Self::cell(&prev.samples[i].beta, width), score, i))
            })
            .collect();
        keys.sort_by(|a, b| a.0.cmp(&b.0).then(better(&(a.1, a.2), &(b.1, b.2))));
        let angles = keys
            .iter()
            .flat_map(|&(_, _, i)| prev.samples[i].beta[..n].iter().copied())
            .collect();
        Near {
            keys,
            angles,
            n,
            delta,
            width,
        }
    }

    fn cell(beta: &[f32], width: f64) -> i64 {
        (beta[0] as f64 / width).floor() as i64
    }

    /// The positions in `keys` of the cells a pose compatible with `beta` can lie in.
    fn cells(&self, beta: &[f32]) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let c = Self::cell(beta, self.width);
        (c - 1..=c + 1).map(|c| {
            self.keys.partition_point(|k| k.0 < c)..self.keys.partition_point(|k| k.0 <= c)
        })
    }

    fn fits(&self, beta: &[f32], j: usize) -> bool {
        compatible(beta, &self.angles[j * self.n..(j + 1) * self.n], self.delta)
    }

    fn entry(&self, j: usize) -> (Score, usize) {
        (self.keys[j].1, self.keys[j].2)
    }

    /// The best predecessor compatible with `beta`.
    fn best(&self, beta: &[f32]) -> Option<(Score, usize)> {
        self.cells(beta)
            .filter_map(|mut run| run.find(|&j| self.fits(beta, j)))
            .map(|j| self.entry(j))
            .min_by(better)
    }

    /// Every predecessor compatible with `beta`.
    fn all<'s>(&'s self, beta: &'s [f32]) -> impl Iterator<Item = (Score, usize)> + 's {
        self.cells(beta)
            .flatten()
            .filter(move |&j| self.fits(beta, j))
            .map(|j| self.entry(j))
    }
}

/// Chooses the chain over `pools` (per tile, best first): unbroken where it can be, then
/// keeping to `prefer` (a pose per tile, from the family the automatic start grows, which
/// reaches furthest over the area) on as many path tiles as it can, then the highest summed
/// fitness. Repair samples it draws are added to their tile's pool, sorted, so the
/// smoothing that follows can keep them.
///
/// Repair works forward, from the poses before a dead tile, so a chain that breaks is
/// chosen again backwards along the path (with what the first pass drew), and the one with
/// fewer breaks is kept: on a path round three sides of a rectangle the forward pass broke
/// going down the last side, where the backward pass climbs it.
pub fn choose<R: Repair>(
    rules: &Rules,
    path: &[[f64; 2]],
    pools: &mut [Vec<Sample>],
    prefer: &[Option<Angles>],
    repair: &mut R,
) -> Result<Chain, R::Error> {
    let order = steps(rules.grid, path);
    let mut chain = jointly(rules, &order, pools, prefer, repair)?;
    let (lifted, drawn) = super::lift::lift(rules, &order, &chain.links, pools, repair)?;
    chain.drawn += drawn;
    if let Some(links) = lifted {
        chain.links = links;
        chain.breaks.clear();
    }
    Ok(chain)
}

/// The Viterbi pass forward along `order` and, where that breaks, backward.
fn jointly<R: Repair>(
    rules: &Rules,
    order: &[(usize, usize)],
    pools: &mut [Vec<Sample>],
    prefer: &[Option<Angles>],
    repair: &mut R,
) -> Result<Chain, R::Error> {
    let forward = one_way(rules, order, pools, prefer, repair)?;
    if forward.breaks.is_empty() {
        return Ok(forward);
    }
    let reversed: Vec<(usize, usize)> = order.iter().rev().copied().collect();
    let mut backward = one_way(rules, &reversed, pools, prefer, repair)?;
    backward.drawn += forward.drawn;
    if backward.breaks.len() >= forward.breaks.len() {
        return Ok(Chain {
            drawn: backward.drawn,
            ..forward
        });
    }
    backward.links.reverse();
    let last = backward.links.iter().map(|l| l.piece).max().unwrap_or(0);
    for l in &mut backward.links {
        l.piece = last - l.piece;
    }
    backward.breaks.reverse();
    Ok(backward)
}

/// The chain along `order`, in that direction.
fn one_way<R: Repair>(
    rules: &Rules,
    order: &[(usize, usize)],
    pools: &mut [Vec<Sample>],
    prefer: &[Option<Angles>],
    repair: &mut R,
) -> Result<Chain, R::Error> {
    let (n, delta) = (rules.n, rules.delta);
    let mut chain = Chain::default();
    let mut done: Vec<Step> = Vec::with_capacity(order.len());
    let mut piece_start = 0;
    for (k, &(segment, t)) in order.iter().enumerate() {
        if rules.stop.now() {
            break;
        }
        let want = prefer.get(t).and_then(Option::as_ref);
        let step = match done.last().filter(|_| k > piece_start) {
            None => opening(candidates(&pools[t]), want, n, delta),
            Some(prev) => {
                let mut step = advance(prev, candidates(&pools[t]), want, n, delta, rules.motion);
                let best = top(prev);
                if !step.alive() || step.back.iter().flatten().all(|&i| i != best) {
                    let (drawn, found) = repair_around(rules, prev, t, pools, repair)?;
                    chain.drawn += drawn;
                    if found > 0 {
                        step = advance(prev, candidates(&pools[t]), want, n, delta, rules.motion);
                    }
                    if !step.alive() {
                        chain.breaks.push(Break {
                            segment,
                            tile: t,
                            candidates: pools[t].len(),
                            drawn,
                            found,
                        });
                        piece_start = k;
                        step = opening(candidates(&pools[t]), want, n, delta);
                    }
                }
                step
            }
        };
        if !step.alive() {
            // Nothing here at all: the next tile starts a piece of its own.
            piece_start = k + 1;
        }
        done.push(step);
    }
    chain.links = backtrack(&order[..done.len()], &done);
    Ok(chain)
}

/// The best living state of a step.
fn top(step: &Step) -> usize {
    step.best_living(1)[0]
}

/// Repairs tile t around the best living poses of `prev` whose chains no candidate of t
/// continues. Returns samples drawn and feasible samples found.
fn repair_around<R: Repair>(
    rules: &Rules,
    prev: &Step,
    t: usize,
    pools: &mut [Vec<Sample>],
    repair: &mut R,
) -> Result<(u64, usize), R::Error> {
    if rules.repair == 0 || !rules.reachable.get(t).copied().unwrap_or(false) {
        return Ok((0, 0));
    }
    let (n, delta) = (rules.n, rules.delta);
    let (mut drawn, mut found) = (0, 0);
    let mut tried: Vec<Angles> = Vec::new();
    for i in prev.best_living(usize::MAX) {
        if tried.len() == REPAIR_AROUND {
            break;
        }
        let pose = prev.samples[i].beta;
        if tried.iter().any(|p| compatible(&p[..n], &pose[..n], delta)) {
            continue;
        }
        tried.push(pose);
        let continued = pools[t]
            .iter()
            .take(CHAIN_WIDTH)
            .any(|s| compatible(&s.beta[..n], &pose[..n], delta));
        if continued {
            continue;
        }
        let Some(bounds) = bounds_of(&[pose], rules.limits, delta) else {
            continue;
        };
        let (new, d) = repair.repair(t, &bounds, &[pose], rules.keep, rules.repair, &|_| true)?;
        drawn += d;
        found += new.len();
        put_ahead(&mut pools[t], new);
    }
    Ok((drawn, found))
}

/// Follows the back pointers from each piece's best last state.
fn backtrack(order: &[(usize, usize)], done: &[Step]) -> Vec<Link> {
    let mut links: Vec<Link> = order
        .iter()
        .map(|&(segment, tile)| Link {
            segment,
            tile,
            sample: None,
            piece: 0,
        })
        .collect();
    let mut k = done.len();
    while k > 0 {
        let last = k - 1;
        if !done[last].alive() {
            k = last;
            continue;
        }
        let mut i = Some(top(&done[last]));
        let mut j = last;
        while let Some(state) = i {
            links[j].sample = Some(done[j].samples[state]);
            i = done[j].back[state];
            if i.is_none() {
                break;
            }
            j -= 1;
        }
        k = j;
    }
    let (mut piece, mut started) = (0, false);
    for j in 0..links.len() {
        if links[j].sample.is_some() {
            let opens =
                j == 0 || links[j - 1].sample.is_none() || done[j].back.iter().all(Option::is_none);
            if started && opens {
                piece += 1;
            }
            started = true;
        }
        links[j].piece = piece;
    }
    links
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Grid;
    use crate::smoothing::NoRepair;

    fn sample(index: u64, b0: f32, fitness: f32) -> Sample {
        Sample::of_joints(index, fitness, &[b0])
    }

    /// A row of `cols` tiles and a path along it, through every tile's centre.
    fn row_of(cols: usize) -> (Grid, Vec<[f64; 2]>) {
        let g = Grid::for_test(cols, 1);
        let at = |c: usize| [g.x_min + (c as f64 + 0.5) * g.side, g.y_min + 0.5 * g.side];
        let path = vec![at(0), at(cols - 1)];
        (g, path)
    }

    fn chain_of(grid: &Grid, path: &[[f64; 2]], pools: &mut [Vec<Sample>]) -> Chain {
        let limits = [[-3.0f32, 3.0]; 7];
        let rules = Rules::for_test(grid, &limits);
        choose(&rules, path, pools, &[], &mut NoRepair).expect("infallible")
    }

    /// The best pose at either end leads to a dead end: greedy growth from either end would
    /// cut the path, the chain looks back and takes the one family that goes through.
    #[test]
    fn the_chain_leaves_a_dead_end_family_for_one_that_continues() {
        let (grid, path) = row_of(4);
        let mut pools = vec![
            vec![sample(0, 0.0, 10.0), sample(1, 1.0, 1.0)],
            vec![sample(2, 0.3, 10.0), sample(3, 1.2, 1.0)],
            vec![sample(5, 2.6, 10.0), sample(4, 1.6, 1.0)],
            vec![sample(7, 3.0, 10.0), sample(6, 1.8, 1.0)],
        ];
        let c = chain_of(&grid, &path, &mut pools);
        assert!(c.breaks.is_empty(), "{:?}", c.breaks);
        let chosen: Vec<u64> = c.links.iter().map(|l| l.sample.unwrap().index).collect();
        assert_eq!(chosen, vec![1, 3, 4, 6]);
        assert!(c.links.iter().all(|l| l.piece == 0));
    }

    /// Of two families that both continue, the one with the higher summed fitness; and where
    /// nothing continues, the chain is cut there and reported, and goes on in a new piece.
    #[test]
    fn the_chain_sums_fitness_and_reports_where_it_breaks() {
        let (grid, path) = row_of(4);
        let mut pools = vec![
            vec![sample(0, 0.0, 5.0), sample(1, 1.0, 4.0)],
            vec![sample(2, 0.2, 1.0), sample(3, 1.2, 4.0)],
            vec![sample(4, 1.4, 1.0)],
            vec![sample(5, -1.0, 1.0)],
        ];
        let c = chain_of(&grid, &path, &mut pools);
        let chosen: Vec<u64> = c.links.iter().map(|l| l.sample.unwrap().index).collect();
        assert_eq!(chosen, vec![1, 3, 4, 5]);
        assert_eq!(c.breaks.len(), 1);
        assert_eq!((c.breaks[0].tile, c.breaks[0].candidates), (3, 1));
        let pieces: Vec<u32> = c.links.iter().map(|l| l.piece).collect();
        assert_eq!(pieces, vec![0, 0, 0, 1]);
    }
}
