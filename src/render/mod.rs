//! Headless pictures of a scenario and its results (the paper's figures): PNG plots of the
//! tiles, of the networks' reached points, of the generator's samples, of the arm, and a GIF
//! of the arm moving along the path. Plain data in, a file out, written atomically; no
//! window and no system fonts, so the pictures come out the same on any machine.
//!
//! Every picture is drawn through one [`Plot`] and its [`View`]; the views are public
//! ([`area_view`], [`arm_view`], [`gif_view`]) so a test can compute where a known point lands.

mod arm;
mod plot;
mod text;
pub mod views;

pub use arm::{MAX_GIF_FRAMES, arm_gif, arm_png, frame_indices};
pub use plot::{
    AREA_LAYOUT, ARM_LAYOUT, GIF_LAYOUT, Layout, LegendKey, Marker, Plot, View, tick_step, ticks,
};
pub use text::{GLYPH, draw_text, text_width};

use crate::scenario::{Grid, Scenario};
use std::path::{Path, PathBuf};

/// An opaque colour, as the PNG stores it.
pub type Rgb = [u8; 3];

pub const BACKGROUND: Rgb = [255, 255, 255];
pub const TEXT: Rgb = [0, 0, 0];
pub const AXIS: Rgb = [30, 30, 30];
pub const LEGEND_EDGE: Rgb = [150, 150, 150];
pub const OBSTACLE: Rgb = [0, 0, 0];
/// Required path points (red crosses).
pub const REQUIRED: Rgb = [220, 0, 0];
/// The dense path as traced by the best network.
pub const DENSE: Rgb = [0, 190, 225];
/// Active tiles in the tiles plot.
pub const ACTIVE: Rgb = [205, 205, 205];
/// Active tiles behind data (results, generator): lighter, so markers keep their contrast.
const ACTIVE_LIGHT: Rgb = [238, 238, 238];
const GRID: Rgb = [150, 150, 150];
/// Tiles of components after the first (the first is [`ACTIVE`]), cycled.
const COMPONENT_COLOURS: [Rgb; 4] = [
    [170, 200, 240],
    [180, 225, 170],
    [215, 190, 235],
    [240, 220, 150],
];
/// Reached tiles holding fewer than `keep` rows.
const SHORT: Rgb = [250, 160, 90];
/// Active tiles no feasible sample reached.
const UNREACHABLE: Rgb = [245, 200, 200];
/// Edges between adjacent tiles whose best rows are incompatible.
const SEAM: Rgb = [200, 0, 160];
const GRID_LIGHT: Rgb = [215, 215, 215];
/// Outline of the working area.
const AREA_EDGE: Rgb = [90, 90, 90];
/// Generator stages (Fig. 10).
pub const SURVIVED: Rgb = [125, 165, 235];
pub const REFINED: Rgb = [245, 140, 20];
pub const SELECTED: Rgb = [0, 110, 40];
/// Arm links, drawn translucent in the pose plot so overlapping poses stay readable.
pub const ARM: Rgb = [30, 80, 200];
pub const ARM_ALPHA: f32 = 0.35;
pub const JOINT: Rgb = [20, 20, 20];
/// One colour per network, in order (cycled); none of them is red, cyan, grey or black.
pub const NET_COLOURS: [Rgb; 8] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [188, 189, 34],
    [23, 190, 160],
];
/// One marker per network, in order (cycled); the cross is left to the required points.
const NET_MARKERS: [Marker; 5] = [
    Marker::Circle,
    Marker::Square,
    Marker::Triangle,
    Marker::Diamond,
    Marker::Plus,
];

/// Margin around the plotted range, as a fraction of its larger side.
pub const MARGIN: f64 = 0.03;

#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("encoding {path}: {source}")]
    Encode {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("nothing to draw for {path}: {what}")]
    Empty { path: PathBuf, what: String },
}

/// The end points one trained network reaches for each path point.
#[derive(Clone, Debug, PartialEq)]
pub struct NetPoints {
    pub label: String,
    pub reached: Vec<[f64; 2]>,
}

fn pad(x: [f64; 2], y: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let m = MARGIN * (x[1] - x[0]).max(y[1] - y[0]);
    ([x[0] - m, x[1] + m], [y[0] - m, y[1] + m])
}

/// The view of the working-area plots (tiles, results, generator).
pub fn area_view(scenario: &Scenario) -> View {
    let (x, y) = pad(scenario.area.x, scenario.area.y);
    View::fit(&AREA_LAYOUT, x, y)
}

/// Working area, the base at the origin and every pose point, padded.
fn arm_range(scenario: &Scenario, poses: &[Vec<[f64; 2]>]) -> ([f64; 2], [f64; 2]) {
    let (mut x, mut y) = (scenario.area.x, scenario.area.y);
    let points = poses.iter().flatten().chain(std::iter::once(&[0.0, 0.0]));
    for p in points.filter(|p| p[0].is_finite() && p[1].is_finite()) {
        x = [x[0].min(p[0]), x[1].max(p[0])];
        y = [y[0].min(p[1]), y[1].max(p[1])];
    }
    pad(x, y)
}

/// The view of [`arm_png`]: it reaches down to the base and includes every pose.
pub fn arm_view(scenario: &Scenario, poses: &[Vec<[f64; 2]>]) -> View {
    let (x, y) = arm_range(scenario, poses);
    View::fit(&ARM_LAYOUT, x, y)
}

/// The view of every frame of [`arm_gif`] (all poses, not only the frames kept).
pub fn gif_view(scenario: &Scenario, poses: &[Vec<[f64; 2]>]) -> View {
    let (x, y) = arm_range(scenario, poses);
    View::fit(&GIF_LAYOUT, x, y)
}

/// Active tiles filled, every tile outlined.
fn draw_tiles(plot: &mut Plot, grid: &Grid, fill: Rgb, line: Rgb) {
    let active = (0..grid.len()).filter(|&i| grid.active.get(i) == Some(&true));
    plot.fill_rects(active.map(|i| grid.rect(i)), fill);
    let (x1, y1) = (
        grid.x_min + grid.cols as f64 * grid.side,
        grid.y_min + grid.rows as f64 * grid.side,
    );
    let vertical = (0..=grid.cols).map(|c| {
        let x = grid.x_min + c as f64 * grid.side;
        ([x, grid.y_min], [x, y1])
    });
    let horizontal = (0..=grid.rows).map(|r| {
        let y = grid.y_min + r as f64 * grid.side;
        ([grid.x_min, y], [x1, y])
    });
    plot.segments(vertical.chain(horizontal), line, 1.0);
}

fn draw_area_edge(plot: &mut Plot, scenario: &Scenario) {
    let ([x0, x1], [y0, y1]) = (scenario.area.x, scenario.area.y);
    plot.polyline(
        &[[x0, y0], [x1, y0], [x1, y1], [x0, y1]],
        AREA_EDGE,
        1.0,
        1.5,
        true,
    );
}

fn draw_obstacles(plot: &mut Plot, scenario: &Scenario) {
    for poly in scenario.polygons() {
        plot.fill_polygon(&poly, OBSTACLE, 1.0);
    }
}

fn draw_path_points(plot: &mut Plot, scenario: &Scenario, size: f32) {
    for &p in &scenario.path {
        plot.marker(p, Marker::Cross, REQUIRED, size, 2.5);
    }
}

fn legend_area(plot: &mut Plot, scenario: &Scenario, active: Rgb) {
    plot.legend(LegendKey::Patch(active), "active tile");
    if !scenario.obstacles.is_empty() {
        plot.legend(LegendKey::Patch(OBSTACLE), "obstacle");
    }
}

/// Encodes as RGB PNG in memory, then writes through a temporary file.
fn save_png(path: &Path, img: image::RgbaImage) -> Result<(), RenderError> {
    use image::ImageEncoder;
    let rgb = image::DynamicImage::ImageRgba8(img).to_rgb8();
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(
            rgb.as_raw(),
            rgb.width(),
            rgb.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|source| RenderError::Encode {
            path: path.into(),
            source,
        })?;
    write_file(path, &bytes)
}

fn write_file(path: &Path, bytes: &[u8]) -> Result<(), RenderError> {
    crate::io::write_atomic(path, bytes).map_err(|source| RenderError::Io {
        path: path.into(),
        source,
    })
}

/// What smoothing made of a tile, for the tiles plot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TileShade {
    Inactive,
    /// Holds `keep` rows, in this component (0: grown from the start).
    Component(u32),
    Short,
    Unreachable,
}

/// Per tile its shade, and the seams as pairs of adjacent tiles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TileMap {
    pub shade: Vec<TileShade>,
    pub seams: Vec<(usize, usize)>,
}

/// The working area with its tiles, active ones shaded, the obstacles and the path points
/// (the paper's Fig. 2 and 4); with a [`TileMap`], the tiles shaded by component and state
/// and the seams drawn between them.
pub fn tiles_png(
    path: &Path,
    scenario: &Scenario,
    grid: &Grid,
    map: Option<&TileMap>,
) -> Result<(), RenderError> {
    let title = format!(
        "{}: tiles of side {}, {} active",
        scenario.name,
        grid.side,
        grid.active_count()
    );
    let mut plot = Plot::new(AREA_LAYOUT, area_view(scenario), title);
    draw_tiles(&mut plot, grid, ACTIVE, GRID);
    if let Some(m) = map {
        draw_tile_map(&mut plot, grid, m);
    }
    draw_area_edge(&mut plot, scenario);
    draw_obstacles(&mut plot, scenario);
    draw_path_points(&mut plot, scenario, 5.0);
    legend_area(&mut plot, scenario, ACTIVE);
    if let Some(m) = map {
        legend_tile_map(&mut plot, m);
    }
    plot.legend(LegendKey::Marker(Marker::Cross, REQUIRED), "path point");
    save_png(path, plot.finish())
}

fn shade_colour(s: TileShade) -> Option<Rgb> {
    match s {
        TileShade::Inactive | TileShade::Component(0) => None,
        TileShade::Component(k) => {
            Some(COMPONENT_COLOURS[(k as usize - 1) % COMPONENT_COLOURS.len()])
        }
        TileShade::Short => Some(SHORT),
        TileShade::Unreachable => Some(UNREACHABLE),
    }
}

/// Tiles of later components and unfilled ones over the active shade; seams on top.
fn draw_tile_map(plot: &mut Plot, grid: &Grid, m: &TileMap) {
    for (t, &s) in m.shade.iter().enumerate() {
        if let Some(c) = shade_colour(s) {
            let [x0, y0, x1, y1] = grid.rect(t);
            let inset = 0.06 * grid.side;
            plot.fill_rects([[x0 + inset, y0 + inset, x1 - inset, y1 - inset]], c);
        }
    }
    let edges = m.seams.iter().map(|&(a, b)| {
        let ([ax0, ay0, ax1, ay1], [bx0, by0, ..]) = (grid.rect(a), grid.rect(b));
        if bx0 > ax0 {
            ([ax1, ay0], [ax1, ay1])
        } else if by0 > ay0 {
            ([ax0, ay1], [ax1, ay1])
        } else {
            ([ax0, ay0], [ax0, ay1])
        }
    });
    plot.segments(edges, SEAM, 3.0);
}

fn legend_tile_map(plot: &mut Plot, m: &TileMap) {
    let mut seen: Vec<TileShade> = m.shade.clone();
    seen.sort_by_key(|s| match s {
        TileShade::Component(k) => (0, *k),
        TileShade::Short => (1, 0),
        TileShade::Unreachable => (2, 0),
        TileShade::Inactive => (3, 0),
    });
    seen.dedup();
    if seen
        .iter()
        .any(|s| matches!(s, TileShade::Component(k) if *k > 0))
    {
        plot.legend(LegendKey::Patch(ACTIVE), "component 0 (from the start)");
    }
    for s in seen {
        if let Some(c) = shade_colour(s) {
            let label = match s {
                TileShade::Component(k) => format!("component {k}"),
                TileShade::Short => "short of rows".into(),
                _ => "unreachable".into(),
            };
            plot.legend(LegendKey::Patch(c), label);
        }
    }
    if !m.seams.is_empty() {
        plot.legend(
            LegendKey::Line(SEAM, 3.0, 1.0),
            format!("seam ({})", m.seams.len()),
        );
    }
}

/// Required path points (red crosses), each network's reached points (its own colour and
/// marker), the dense path traced by the best network (cyan) and the obstacles (the
/// paper's Fig. 3, 5, 7, 8, 9, 11).
pub fn results_png(
    path: &Path,
    scenario: &Scenario,
    grid: &Grid,
    nets: &[NetPoints],
    dense: &[[f64; 2]],
) -> Result<(), RenderError> {
    let title = format!("{}: required and reached points", scenario.name);
    let mut plot = Plot::new(AREA_LAYOUT, area_view(scenario), title);
    draw_tiles(&mut plot, grid, ACTIVE_LIGHT, GRID_LIGHT);
    draw_area_edge(&mut plot, scenario);
    draw_obstacles(&mut plot, scenario);
    // Drawn over the obstacle: a path that enters it is a failure to see.
    plot.polyline(dense, DENSE, 1.0, 2.0, false);
    for (k, net) in nets.iter().enumerate() {
        let (c, m) = (
            NET_COLOURS[k % NET_COLOURS.len()],
            NET_MARKERS[k % NET_MARKERS.len()],
        );
        for &p in &net.reached {
            plot.marker(p, m, c, 5.0, 1.8);
        }
    }
    // Last, so an accurate network's markers do not hide the targets.
    draw_path_points(&mut plot, scenario, 6.0);
    plot.legend(LegendKey::Marker(Marker::Cross, REQUIRED), "required point");
    for (k, net) in nets.iter().enumerate() {
        let key = LegendKey::Marker(
            NET_MARKERS[k % NET_MARKERS.len()],
            NET_COLOURS[k % NET_COLOURS.len()],
        );
        plot.legend(key, net.label.clone());
    }
    if !dense.is_empty() {
        plot.legend(LegendKey::Line(DENSE, 2.0, 1.0), "dense path (best)");
    }
    legend_area(&mut plot, scenario, ACTIVE_LIGHT);
    save_png(path, plot.finish())
}

/// End points of the pooled samples by stage: survived smoothing, added by refinement,
/// selected for training, drawn in that order so the selection stays on top (Fig. 10).
pub fn generator_png(
    path: &Path,
    scenario: &Scenario,
    grid: &Grid,
    survived: &[[f32; 2]],
    refined: &[[f32; 2]],
    selected: &[[f32; 2]],
) -> Result<(), RenderError> {
    let title = format!("{}: pooled samples by stage", scenario.name);
    let mut plot = Plot::new(AREA_LAYOUT, area_view(scenario), title);
    draw_tiles(&mut plot, grid, ACTIVE_LIGHT, GRID_LIGHT);
    draw_area_edge(&mut plot, scenario);
    draw_obstacles(&mut plot, scenario);
    let wide = |pts: &[[f32; 2]]| {
        pts.iter()
            .map(|p| [p[0] as f64, p[1] as f64])
            .collect::<Vec<_>>()
    };
    plot.dots(wide(survived), SURVIVED, 2);
    plot.dots(wide(refined), REFINED, 2);
    plot.dots(wide(selected), SELECTED, 3);
    plot.legend(
        LegendKey::Dot(SURVIVED),
        format!("survived smoothing ({})", survived.len()),
    );
    plot.legend(
        LegendKey::Dot(REFINED),
        format!("added by refinement ({})", refined.len()),
    );
    plot.legend(
        LegendKey::Dot(SELECTED),
        format!("selected ({})", selected.len()),
    );
    legend_area(&mut plot, scenario, ACTIVE_LIGHT);
    save_png(path, plot.finish())
}
