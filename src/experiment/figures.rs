//! The figures of a run: tiles, results, generator, arm and its GIF (the paper's Fig. 2-12).

use super::{DenseCheck, RunError, TrainedNet};
use crate::generate::{Generated, TileState};
use crate::render::{self, NetPoints};
use crate::scenario::Scenario;
use crate::tiles::Origin;
use std::path::{Path, PathBuf};

/// What the tiles plot shows of the generation.
fn tile_map(g: &Generated) -> render::TileMap {
    use render::TileShade;
    let shade = g
        .tiles
        .iter()
        .map(|t| match t.state {
            TileState::Inactive => TileShade::Inactive,
            TileState::Unreachable => TileShade::Unreachable,
            TileState::Short => TileShade::Short,
            TileState::Kept | TileState::Repaired => TileShade::Component(t.component.unwrap_or(0)),
        })
        .collect();
    render::TileMap {
        shade,
        seams: g.seams.iter().map(|s| (s.a, s.b)).collect(),
    }
}

pub(super) fn draw(
    s: &Scenario,
    g: &Generated,
    nets: &[TrainedNet],
    chosen: usize,
    dense: &DenseCheck,
    out: &Path,
) -> Result<Vec<PathBuf>, RunError> {
    let grid = &g.grid;
    let f = |name: &str| out.join(name);
    render::tiles_png(&f("tiles.png"), s, grid, Some(&tile_map(g)))?;
    let points: Vec<NetPoints> = nets
        .iter()
        .enumerate()
        .map(|(i, n)| NetPoints {
            label: format!(
                "{} run {}{}: max {:.2} %",
                n.method.name().to_uppercase(),
                n.run,
                if i == chosen { " (best)" } else { "" },
                n.summary.max_rel_pct
            ),
            reached: n.path.iter().map(|p| p.reached).collect(),
        })
        .collect();
    render::results_png(&f("results.png"), s, grid, &points, &dense.reached)?;
    let (mut survived, mut refined) = (Vec::new(), Vec::new());
    for tile in &g.smoothed.tiles {
        for smp in tile {
            match smp.origin() {
                Origin::Generated => survived.push(smp.end_xy()),
                Origin::Refined(_) | Origin::Repaired => refined.push(smp.end_xy()),
            }
        }
    }
    let selected: Vec<[f32; 2]> = g.rows.iter().map(|r| r.sample.end_xy()).collect();
    render::generator_png(&f("generator.png"), s, grid, &survived, &refined, &selected)?;
    let links = &s.arm.links;
    let path_poses: Vec<Vec<[f64; 2]>> = nets[chosen]
        .path
        .iter()
        .map(|p| crate::arm::forward(links, &p.beta))
        .collect();
    render::arm_png(&f("arm.png"), s, &path_poses)?;
    let limits = s.limits_rad();
    let dense_poses: Vec<Vec<[f64; 2]>> = dense
        .points
        .iter()
        .map(|&p| crate::arm::forward(links, &nets[chosen].net.pose(p, &limits)))
        .collect();
    render::arm_gif(&f("arm.gif"), s, &dense_poses, 60)?;
    Ok([
        "tiles.png",
        "results.png",
        "generator.png",
        "arm.png",
        "arm.gif",
    ]
    .iter()
    .map(|n| f(n))
    .collect())
}
