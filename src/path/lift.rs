//! The path's chain lifted off the obstacles (issue 20). The pools keep each tile's best
//! samples by the scenario's fitness, the summed clearance of the joints, which favours arms
//! stretched away from the obstacles with one link grazing them, so the one family that
//! follows a whole path can come out of the joint pass grazing an obstacle, and networks
//! trained on it cut the obstacle there (`wrap`'s pentagon; the numbers are in
//! `docs/measurements.md`). So where the chain comes closer than [`GOAL`], the path is walked
//! again from the clearest poses of either end tile: each tile's pose drawn by repair around
//! its predecessor's (compatible, the motion between them clear of the obstacles), the
//! clearest kept, up to [`GOAL`], then the nearest. The walk that keeps the most clearance
//! everywhere replaces the chain if it keeps more than the chain does. It is a random
//! search, not a guarantee: most walks die at a path's narrow places, and on a path round
//! three sides of a rectangle none gets past the corner where F4 turns the last link down,
//! so the chain stays.

use crate::motion::Motion;
use crate::smoothing::{Angles, Link, Repair, Rules, bounds_of, compatible};
use crate::tiles::{Sample, put_ahead};

/// Clearance wanted along the path, in margins ([`crate::motion::MARGIN`]): 8 units for the
/// paper's arm, which the walk's choice of the clearest pose reaches on most of `wrap`'s
/// path. A pose clearer than that is no better.
pub const GOAL: f32 = 8.0;

/// Distinct seeds (pairwise incompatible: other families) walked from each end tile.
const SEEDS: usize = 4;

/// Accepted repair draws per step, looked at with the tile's candidates.
const NEED: usize = 8;

/// The least clearance of a chain's poses, capped at `goal`: 0 where a pose crosses itself
/// or a tile has none.
fn least_clearance(
    m: &Motion,
    n: usize,
    goal: f32,
    poses: impl IntoIterator<Item = Option<Sample>>,
) -> f32 {
    poses
        .into_iter()
        .map(|p| {
            p.and_then(|s| m.clearance_up_to(&s.beta[..n], goal))
                .unwrap_or(0.0)
        })
        .fold(goal, f32::min)
}

/// The walked chain (its links along `order`, one piece) and the repair samples drawn,
/// where a walk from either end keeps more clearance than `links`; None otherwise.
pub fn lift<R: Repair>(
    rules: &Rules,
    order: &[(usize, usize)],
    links: &[Link],
    pools: &mut [Vec<Sample>],
    repair: &mut R,
) -> Result<(Option<Vec<Link>>, u64), R::Error> {
    let Some(m) = rules.motion else {
        return Ok((None, 0));
    };
    let goal = m.margin() * GOAL;
    let unbroken = links.iter().all(|l| l.piece == 0 && l.sample.is_some());
    let mut best =
        unbroken.then(|| least_clearance(m, rules.n, goal, links.iter().map(|l| l.sample)));
    if rules.repair == 0 || order.is_empty() || best.is_some_and(|c| c >= goal) {
        return Ok((None, 0));
    }
    let mut drawn = 0;
    let mut chosen = None;
    let reversed: Vec<(usize, usize)> = order.iter().rev().copied().collect();
    for (forward, way) in [(true, order), (false, &reversed[..])] {
        for seed in seeds(rules, m, goal, &pools[way[0].1]) {
            if rules.stop.now() {
                return Ok((None, drawn));
            }
            let (walked, d) = walk(rules, m, goal, way, seed, pools, repair)?;
            drawn += d;
            let Some(mut poses) = walked else { continue };
            let c = least_clearance(m, rules.n, goal, poses.iter().copied().map(Some));
            if best.is_none_or(|b| c > b) {
                if !forward {
                    poses.reverse();
                }
                best = Some(c);
                chosen = Some(poses);
            }
        }
    }
    let links = chosen.map(|poses| {
        order
            .iter()
            .zip(poses)
            .map(|(&(segment, tile), s)| Link {
                segment,
                tile,
                sample: Some(s),
                piece: 0,
            })
            .collect()
    });
    Ok((links, drawn))
}

/// Up to [`SEEDS`] of a tile's candidates, clearest first, each incompatible with those
/// before it.
fn seeds(rules: &Rules, m: &Motion, goal: f32, pool: &[Sample]) -> Vec<Sample> {
    let n = rules.n;
    let mut by_clearance: Vec<(f32, Sample)> = pool
        .iter()
        .filter_map(|s| m.clearance_up_to(&s.beta[..n], goal).map(|c| (c, *s)))
        .filter(|&(c, _)| c >= m.margin())
        .collect();
    by_clearance.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.rank(&b.1)));
    let mut out: Vec<Sample> = Vec::new();
    for (_, s) in by_clearance {
        if out.len() == SEEDS {
            break;
        }
        if !out
            .iter()
            .any(|o| compatible(&o.beta[..n], &s.beta[..n], rules.delta))
        {
            out.push(s);
        }
    }
    out
}

/// The poses of a walk along `way` from `seed` (in `way`'s order), or None where a step
/// found no pose clear of the obstacles that the motion from its predecessor passes to.
fn walk<R: Repair>(
    rules: &Rules,
    m: &Motion,
    goal: f32,
    way: &[(usize, usize)],
    seed: Sample,
    pools: &mut [Vec<Sample>],
    repair: &mut R,
) -> Result<(Option<Vec<Sample>>, u64), R::Error> {
    let mut poses = vec![seed];
    let mut drawn = 0;
    for &(_, t) in &way[1..] {
        if rules.stop.now() {
            return Ok((None, drawn));
        }
        let prev = poses.last().expect("the seed").beta;
        let (next, d) = step(rules, m, goal, t, &prev, pools, repair)?;
        drawn += d;
        let Some(next) = next else {
            return Ok((None, drawn));
        };
        poses.push(next);
    }
    Ok((Some(poses), drawn))
}

/// Tile t's pose after `prev`: of its candidates and repair draws around `prev` that are
/// compatible, clear by the margin and passed to by the motion from `prev`, the clearest
/// up to `goal`, then the nearest to `prev`. The draws join the tile's pool.
fn step<R: Repair>(
    rules: &Rules,
    m: &Motion,
    goal: f32,
    t: usize,
    prev: &Angles,
    pools: &mut [Vec<Sample>],
    repair: &mut R,
) -> Result<(Option<Sample>, u64), R::Error> {
    let n = rules.n;
    // A continuation's clearance (up to `goal`), or None where it is not one.
    let clearance = |s: &Sample| {
        if !compatible(&s.beta[..n], &prev[..n], rules.delta) {
            return None;
        }
        m.clearance_up_to(&s.beta[..n], goal)
            .filter(|&c| c >= m.margin() && m.passes(&prev[..n], &s.beta[..n]))
    };
    let accept = |s: &Sample| clearance(s).is_some();
    let mut drawn = 0;
    if rules.reachable.get(t).copied().unwrap_or(false)
        && let Some(bounds) = bounds_of(&[*prev], rules.limits, rules.delta)
    {
        let (new, d) = repair.repair(t, &bounds, &[*prev], NEED, rules.repair, &accept)?;
        drawn = d;
        put_ahead(&mut pools[t], new);
    }
    let far = |s: &Sample| {
        (0..n)
            .map(|i| (s.beta[i] - prev[i]).abs())
            .fold(0.0f32, f32::max)
    };
    let best = pools[t]
        .iter()
        .filter_map(|s| clearance(s).map(|c| ((c, -far(s)), *s)))
        .max_by(|(a, sa), (b, sb)| {
            a.0.total_cmp(&b.0)
                .then(a.1.total_cmp(&b.1))
                .then(sb.rank(sa))
        })
        .map(|(_, s)| s);
    Ok((best, drawn))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::{Grid, builtin};
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    /// Random poses of the paper's arm beside obstacle-refined's rectangle: the seeds are
    /// clear by the margin, clearest first, pairwise incompatible, and none left out is both
    /// clearer than the last seed and incompatible with every seed.
    #[test]
    fn seeds_are_the_clearest_poses_of_distinct_families() {
        let s = builtin("obstacle-refined").expect("built-in");
        let grid = Grid::new(&s);
        let m = Motion::for_scenario(&s).expect("an obstacle");
        let limit = 120f32.to_radians();
        let limits = [[-limit, limit]; 7];
        let rules = Rules {
            motion: Some(&m),
            ..Rules::for_test(&grid, &limits)
        };
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let pool: Vec<Sample> = (0..4000u64)
            .map(|index| {
                let beta: [f32; 7] = std::array::from_fn(|_| rng.random_range(-limit..limit));
                Sample::of_joints(index, 0.0, &beta)
            })
            .collect();
        let goal = m.margin() * GOAL;
        let clear = |s: &Sample| m.clearance_up_to(&s.beta[..7], goal);
        let out = seeds(&rules, &m, goal, &pool);
        assert_eq!(out.len(), SEEDS);
        for w in out.windows(2) {
            assert!(clear(&w[0]) >= clear(&w[1]));
        }
        for (i, a) in out.iter().enumerate() {
            assert!(clear(a).is_some_and(|c| c >= m.margin()));
            for b in &out[i + 1..] {
                assert!(!compatible(&a.beta[..7], &b.beta[..7], 0.5));
            }
        }
        let last = clear(out.last().expect("seeds")).expect("clear");
        for p in &pool {
            let distinct = out
                .iter()
                .all(|o| !compatible(&o.beta[..7], &p.beta[..7], 0.5));
            assert!(
                !(distinct && clear(p).is_some_and(|c| c > last)),
                "a clearer pose of another family left out: {:?}",
                clear(p)
            );
        }
        assert_eq!(
            least_clearance(&m, 7, goal, out.iter().copied().map(Some)),
            last
        );
    }
}
