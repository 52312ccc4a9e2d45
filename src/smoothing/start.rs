//! The automatic start (`start = "auto"`, SPEC 6b). The start tile's best pose picks the
//! family of poses smoothing carries outward, and a poor one (an arm curled under at a joint
//! limit) cannot reach half the area. Each candidate is scored by growing its first
//! component over the pools already in memory, without repair: a tile joins if any of its
//! samples is compatible with its filled neighbours (repair would top it up). The best:
//! most path tiles in the first component, then most tiles, then nearest the centre.

use super::graph::{grow, keys};
use super::{Angles, Rules, compatible_all, neighbours};
use crate::tiles::Sample;
use rayon::prelude::*;

/// How a candidate start did.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Score {
    pub tile: usize,

    /// Path tiles in the first component.
    pub path_tiles: usize,
    /// Tiles in the first component.
    pub tiles: usize,
    /// From the tile's centre to the centroid of the active tiles.
    pub centre_distance: f64,
}

impl Score {
    /// `Less` is better.
    fn rank(&self, o: &Self) -> std::cmp::Ordering {
        o.path_tiles
            .cmp(&self.path_tiles)
            .then(o.tiles.cmp(&self.tiles))
            .then(self.centre_distance.total_cmp(&o.centre_distance))
            .then(self.tile.cmp(&o.tile))
    }
}

#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct StartChoice {
    pub chosen: Score,
    pub runner_up: Option<Score>,
    /// Candidates scored.
    pub candidates: usize,
}

/// Scores every candidate and picks the best; None if no active tile holds a sample.
pub fn choose_start(rules: &Rules, pools: &[Vec<Sample>]) -> Option<StartChoice> {
    let list = candidates(rules, pools);
    let centre = centroid(rules);
    let mut scores: Vec<Score> = list
        .par_iter()
        .map(|&t| score(rules, pools, t, centre))
        .collect();
    scores.sort_by(Score::rank);
    let chosen = *scores.first()?;
    Some(StartChoice {
        chosen,
        runner_up: scores.get(1).copied(),
        candidates: scores.len(),
    })
}

/// How a start at `tile` scores, as a candidate would.
pub fn score_of(rules: &Rules, pools: &[Vec<Sample>], tile: usize) -> Score {
    score(rules, pools, tile, centroid(rules))
}

/// Every path tile, and a lattice of others about 20 strong, that hold a sample.
fn candidates(rules: &Rules, pools: &[Vec<Sample>]) -> Vec<usize> {
    let grid = rules.grid;
    // A square lattice in the plane, a cubic one in space.
    let dims = if grid.layers > 1 { 3 } else { 2 };
    let per = grid.active_count() as f64 / 20.0;
    let side = if dims == 3 { per.cbrt() } else { per.sqrt() };
    let step = (side.round() as usize).max(1);
    let mut list: Vec<usize> = rules.path.to_vec();
    list.extend((0..grid.len()).filter(|&t| {
        let cell = grid.cell(t);
        grid.active[t] && cell[..dims].iter().all(|&c| c % step == step / 2)
    }));
    list.sort_unstable();
    list.dedup();
    list.retain(|&t| !pools[t].is_empty());
    list
}

fn centroid(rules: &Rules) -> [f64; 3] {
    let grid = rules.grid;
    let (mut sum, mut count) = ([0.0; 3], 0.0);
    for t in (0..grid.len()).filter(|&t| grid.active[t]) {
        let c = centre(rules, t);
        sum = [sum[0] + c[0], sum[1] + c[1], sum[2] + c[2]];
        count += 1.0;
    }
    sum.map(|v| v / count)
}

fn centre(rules: &Rules, t: usize) -> [f64; 3] {
    let [lo, hi] = rules.grid.bounds(t);
    std::array::from_fn(|k| (lo[k] + hi[k]) / 2.0)
}

/// The first component grown from `start` over the pools, without repair.
fn score(rules: &Rules, pools: &[Vec<Sample>], start: usize, centroid: [f64; 3]) -> Score {
    let best = family(rules, pools, start);
    let c = centre(rules, start);
    Score {
        tile: start,
        path_tiles: rules.path.iter().filter(|&&t| best[t].is_some()).count(),
        tiles: best.iter().flatten().count(),
        centre_distance: ((c[0] - centroid[0]).powi(2)
            + (c[1] - centroid[1]).powi(2)
            + (c[2] - centroid[2]).powi(2))
        .sqrt(),
    }
}

/// The family of poses grown from `start`'s best sample over the pools without repair: the
/// pose each tile of its first component took (None: not reached).
pub fn family(rules: &Rules, pools: &[Vec<Sample>], start: usize) -> Vec<Option<Angles>> {
    let grid = rules.grid;
    let (n, delta) = (rules.n, rules.delta);
    let keys = keys(rules, start);
    let mut best: Vec<Option<Angles>> = vec![None; grid.len()];
    best[start] = Some(pools[start][0].beta);
    let mut filled = vec![false; grid.len()];
    filled[start] = true;
    let _ = grow::<std::convert::Infallible>(
        grid,
        &keys,
        &[start],
        &mut filled,
        |t, parent, filled| {
            let mut refs = vec![best[parent].expect("a filled parent")];
            refs.extend(
                neighbours(grid, t)
                    .filter(|&q| q != parent && filled[q])
                    .filter_map(|q| best[q]),
            );
            let first = |refs: &[Angles]| {
                pools[t]
                    .iter()
                    .find(|s| compatible_all(s, refs, n, delta))
                    .map(|s| s.beta)
            };
            best[t] = first(&refs).or_else(|| first(&refs[..1]));
            Ok(best[t].is_some())
        },
    );
    best
}
