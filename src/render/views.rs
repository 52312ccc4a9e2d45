//! A spatial scenario in three orthographic views side by side in one PNG (SPEC 11): top
//! (x, y), front (x, z) and side (y, z). Each view shades the voxel columns behind a point
//! by what they got and draws the obstacles, the floor, the path, and arm poses as capsules.

use super::plot::{Layout, Plot, View};
use super::{ARM, LegendKey, Marker, OBSTACLE, REQUIRED, RenderError, Rgb, TileShade, save_png};
use crate::scenario::Grid;
use crate::scenario::spatial::Shape;
use std::path::Path;

/// One view's size: three of them make the picture.
pub const VIEW_LAYOUT: Layout = Layout {
    width: 560,
    height: 560,
    insets: [64, 36, 16, 48],
    title_scale: 1,
    label_scale: 1,
    tick_scale: 1,
};
/// The last view's, with room on its right for the legend.
pub const LEGEND_LAYOUT: Layout = Layout {
    width: 800,
    insets: [64, 36, 256, 48],
    ..VIEW_LAYOUT
};

const FULL: Rgb = [150, 200, 150];
const SHORT: Rgb = [250, 160, 90];
const UNREACHED: Rgb = [245, 200, 200];
const FLOOR: Rgb = [120, 90, 60];

/// What the picture shows.
pub struct SpatialFigure<'a> {
    pub title: &'a str,
    pub grid: &'a Grid,
    /// Per voxel: inactive, holding `keep` rows (any component), short, or holding none.
    pub shades: &'a [TileShade],
    pub obstacles: &'a [Shape],
    pub floor: Option<f64>,
    pub path: &'a [[f64; 3]],
    /// Arm poses: the capsules' points p_0..p_n, e of each, and one radius per capsule.
    pub poses: &'a [Vec<[f64; 3]>],
    pub radii: &'a [f64],
}

/// The world axes each view shows, as (horizontal, vertical), and its name.
pub const VIEWS: [(usize, usize, &str); 3] = [(0, 1, "top"), (0, 2, "front"), (1, 2, "side")];

/// The layout of view k: the last one holds the legend.
pub fn layout_of(k: usize) -> Layout {
    if k + 1 == VIEWS.len() {
        LEGEND_LAYOUT
    } else {
        VIEW_LAYOUT
    }
}

/// The view of the axes (u, v) in `layout` over the figure's grid, the robot's base and its
/// poses.
pub fn spatial_view(layout: &Layout, fig: &SpatialFigure, u: usize, v: usize) -> View {
    let g = fig.grid;
    let mut lo = [g.x_min, g.y_min, g.z_min];
    let n = [g.cols, g.rows, g.layers];
    let mut hi: [f64; 3] = std::array::from_fn(|k| lo[k] + n[k] as f64 * g.side);
    let reach = fig.radii.iter().copied().fold(0.0, f64::max);
    for p in fig.poses.iter().flatten().chain(&[[0.0; 3]]) {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k] - reach);
            hi[k] = hi[k].max(p[k] + reach);
        }
    }
    let pad = |k: usize| {
        let m = 0.05 * (hi[k] - lo[k]);
        [lo[k] - m, hi[k] + m]
    };
    View::fit(layout, pad(u), pad(v))
}

fn shade_rank(s: TileShade) -> Option<(u8, Rgb)> {
    match s {
        TileShade::Inactive => None,
        TileShade::Unreachable => Some((1, UNREACHED)),
        TileShade::Short => Some((2, SHORT)),
        TileShade::Component(_) => Some((3, FULL)),
    }
}

/// Each column of voxels along the view's depth axis, in the colour of the best state any
/// of its voxels reached (full over short over unreached).
fn draw_columns(plot: &mut Plot, fig: &SpatialFigure, u: usize, v: usize) {
    let g = fig.grid;
    let mut best: std::collections::HashMap<(usize, usize), (u8, Rgb)> = Default::default();
    for (t, &s) in fig.shades.iter().enumerate() {
        let Some(r) = shade_rank(s) else { continue };
        let c = g.cell(t);
        let e = best.entry((c[u], c[v])).or_insert(r);
        if r.0 > e.0 {
            *e = r;
        }
    }
    let lo = [g.x_min, g.y_min, g.z_min];
    let mut cells: Vec<((usize, usize), Rgb)> =
        best.into_iter().map(|(k, (_, c))| (k, c)).collect();
    cells.sort_by_key(|&(k, _)| k);
    for colour in [UNREACHED, SHORT, FULL] {
        let rects = cells
            .iter()
            .filter(|(_, c)| *c == colour)
            .map(|&((a, b), _)| {
                let (x0, y0) = (lo[u] + a as f64 * g.side, lo[v] + b as f64 * g.side);
                let inset = 0.06 * g.side;
                [
                    x0 + inset,
                    y0 + inset,
                    x0 + g.side - inset,
                    y0 + g.side - inset,
                ]
            });
        plot.fill_rects(rects, colour);
    }
}

fn draw_obstacles(plot: &mut Plot, obstacles: &[Shape], u: usize, v: usize) {
    let scale = plot.view().scale as f32;
    for o in obstacles {
        match o {
            Shape::Box(b) => {
                let (lo, hi) = (b.lo(), b.hi());
                let corners = [
                    [lo[u], lo[v]],
                    [hi[u], lo[v]],
                    [hi[u], hi[v]],
                    [lo[u], hi[v]],
                ];
                plot.fill_polygon(&corners, OBSTACLE, 0.55);
            }
            Shape::Sphere(s) => {
                let c = [s.center[u], s.center[v]];
                plot.disc(c, s.radius as f32 * scale, OBSTACLE, 0.55);
            }
            Shape::Capsule(c) => {
                let seg = [[c.a[u], c.a[v]], [c.b[u], c.b[v]]];
                plot.polyline(&seg, OBSTACLE, 0.55, 2.0 * c.radius as f32 * scale, false);
            }
        }
    }
}

/// The arm's capsules, each a stroke as wide as its diameter with round ends.
fn draw_poses(plot: &mut Plot, fig: &SpatialFigure, u: usize, v: usize) {
    let scale = plot.view().scale as f32;
    for pose in fig.poses {
        for (k, w) in pose.windows(2).enumerate() {
            let seg = [[w[0][u], w[0][v]], [w[1][u], w[1][v]]];
            let width = (2.0 * fig.radii[k] as f32 * scale).max(2.0);
            plot.polyline(&seg, ARM, 0.1, width, false);
        }
        let axis: Vec<[f64; 2]> = pose.iter().map(|p| [p[u], p[v]]).collect();
        plot.polyline(&axis, ARM, 0.8, 1.5, false);
    }
}

fn panel(fig: &SpatialFigure, k: usize) -> image::RgbaImage {
    const AXES: [&str; 3] = ["x", "y", "z"];
    let (u, v, name) = VIEWS[k];
    let title = if k == 0 {
        format!("{}: {name} ({}, {})", fig.title, AXES[u], AXES[v])
    } else {
        format!("{name} ({}, {})", AXES[u], AXES[v])
    };
    let layout = layout_of(k);
    let mut plot = Plot::new(layout, spatial_view(&layout, fig, u, v), title);
    plot.set_axes([AXES[u], AXES[v]]);
    draw_columns(&mut plot, fig, u, v);
    draw_obstacles(&mut plot, fig.obstacles, u, v);
    if let (Some(z), 2) = (fig.floor, v) {
        let view = *plot.view();
        plot.polyline(&[[view.x[0], z], [view.x[1], z]], FLOOR, 1.0, 2.0, false);
    }
    draw_poses(&mut plot, fig, u, v);
    let path: Vec<[f64; 2]> = fig.path.iter().map(|p| [p[u], p[v]]).collect();
    plot.polyline(&path, REQUIRED, 0.9, 2.0, false);
    for &p in &path {
        plot.marker(p, Marker::Cross, REQUIRED, 5.0, 2.0);
    }
    if k + 1 == VIEWS.len() {
        plot.legend(LegendKey::Patch(FULL), "keep rows");
        plot.legend(LegendKey::Patch(SHORT), "short");
        plot.legend(LegendKey::Patch(UNREACHED), "no rows");
        plot.legend(LegendKey::Patch(OBSTACLE), "obstacle");
        plot.legend(LegendKey::Line(FLOOR, 1.0, 2.0), "floor");
        plot.legend(LegendKey::Line(ARM, 0.5, 6.0), "arm (capsules)");
        plot.legend(LegendKey::Marker(Marker::Cross, REQUIRED), "path point");
    }
    plot.finish()
}

/// The three views side by side (the voxel columns shaded by the best state along the
/// depth), written to `path`.
pub fn views_png(path: &Path, fig: &SpatialFigure) -> Result<(), RenderError> {
    save_png(path, views_image(fig))
}

/// The picture [`views_png`] writes.
pub fn views_image(fig: &SpatialFigure) -> image::RgbaImage {
    let panels: Vec<image::RgbaImage> = (0..VIEWS.len()).map(|k| panel(fig, k)).collect();
    let width = panels.iter().map(|p| p.width()).sum();
    let mut out = image::RgbaImage::from_pixel(width, VIEW_LAYOUT.height, image::Rgba([255; 4]));
    let mut x = 0;
    for p in &panels {
        image::imageops::replace(&mut out, p, x as i64, 0);
        x += p.width();
    }
    out
}
