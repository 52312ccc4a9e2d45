//! The grid of the working area and its active mask: square tiles of a planar area (SPEC
//! section 2) or cubic voxels of a spatial one (SPEC 11), one type, so that every stage
//! over the grid (pools, smoothing, seams, selection) is one implementation. A planar grid
//! has one layer.

use super::Scenario;
use super::spatial::{Shape, SpatialScenario};
use crate::geometry::capsule::{capsule_meets_box, point_box_dist2};

#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    pub x_min: f64,
    pub y_min: f64,
    pub side: f64,
    pub cols: usize,
    pub rows: usize,
    /// Layers along z: 1 for a planar area.
    pub layers: usize,
    /// The lowest layer's z (0 for a planar area).
    pub z_min: f64,
    /// Index = (layer * rows + row) * cols + col.
    pub active: Vec<bool>,
}

/// Tolerance for "the tile lies inside the region" on tile-aligned coordinates.
const ALIGN_EPS: f64 = 1e-9;

impl Grid {
    pub fn new(s: &Scenario) -> Self {
        let a = s.area;
        let count = |lo: f64, hi: f64| (((hi - lo) / a.tile) - ALIGN_EPS).ceil().max(1.0) as usize;
        let (cols, rows) = (count(a.x[0], a.x[1]), count(a.y[0], a.y[1]));
        let region = s.active.unwrap_or(super::Region { x: a.x, y: a.y });
        let polygons = s.polygons();
        let mut active = vec![false; cols * rows];
        for r in 0..rows {
            for c in 0..cols {
                let [x0, y0, x1, y1] = tile_rect(a.x[0], a.y[0], a.tile, c, r);
                let eps = ALIGN_EPS * a.tile.max(1.0);
                let inside = x0 >= region.x[0] - eps
                    && x1 <= region.x[1] + eps
                    && y0 >= region.y[0] - eps
                    && y1 <= region.y[1] + eps;
                let blocked = polygons
                    .iter()
                    .any(|p| clipped_area(p, [x0, y0, x1, y1]) > 1e-9 * a.tile * a.tile);
                active[r * cols + c] = inside && !blocked;
            }
        }
        Self {
            x_min: a.x[0],
            y_min: a.y[0],
            side: a.tile,
            cols,
            rows,
            layers: 1,
            z_min: 0.0,
            active,
        }
    }

    /// The voxels of a spatial scenario: active where they lie in the active box and meet
    /// no obstacle with positive volume.
    pub fn voxels(s: &SpatialScenario) -> Self {
        let a = &s.file.area;
        let count =
            |[lo, hi]: [f64; 2]| (((hi - lo) / a.voxel) - ALIGN_EPS).ceil().max(1.0) as usize;
        let mut g = Grid {
            x_min: a.x[0],
            y_min: a.y[0],
            side: a.voxel,
            cols: count(a.x),
            rows: count(a.y),
            layers: count(a.z),
            z_min: a.z[0],
            active: Vec::new(),
        };
        let region = s.file.active.unwrap_or(super::spatial::Cuboid {
            x: a.x,
            y: a.y,
            z: a.z,
        });
        let (rlo, rhi) = (region.lo(), region.hi());
        let eps = ALIGN_EPS * a.voxel.max(1.0);
        g.active = (0..g.len())
            .map(|v| {
                let [lo, hi] = g.bounds(v);
                let inside = (0..3).all(|k| lo[k] >= rlo[k] - eps && hi[k] <= rhi[k] + eps);
                inside && !s.obstacles.iter().any(|o| overlaps(o, lo, hi))
            })
            .collect();
        g
    }

    /// A unit test's grid: `cols` by `rows` tiles of free's size and origin, all active.
    #[cfg(test)]
    pub(crate) fn for_test(cols: usize, rows: usize) -> Self {
        let mut g = Grid::new(&crate::scenario::builtin("free").expect("built-in"));
        (g.cols, g.rows, g.active) = (cols, rows, vec![true; cols * rows]);
        g
    }

    pub fn len(&self) -> usize {
        self.cols * self.rows * self.layers
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, col: usize, row: usize) -> usize {
        row * self.cols + col
    }

    /// Column and row of a tile (of a voxel: within its layer).
    pub fn col_row(&self, index: usize) -> (usize, usize) {
        (index % self.cols, (index / self.cols) % self.rows)
    }

    /// Column, row and layer.
    pub fn cell(&self, index: usize) -> [usize; 3] {
        let (c, r) = self.col_row(index);
        [c, r, index / (self.cols * self.rows)]
    }

    pub fn index3(&self, [c, r, l]: [usize; 3]) -> usize {
        (l * self.rows + r) * self.cols + c
    }

    /// The cells sharing a side with one (an edge in the plane, a face in space), in the
    /// order -x, +x, -y, +y, -z, +z, where they lie in the grid.
    pub fn neighbours(&self, index: usize) -> impl Iterator<Item = usize> + '_ {
        let cell = self.cell(index);
        let dims = [self.cols, self.rows, self.layers];
        (0..6).filter_map(move |d| {
            let (k, up) = (d / 2, d % 2 == 1);
            let mut n = cell;
            if up && cell[k] + 1 < dims[k] {
                n[k] += 1;
            } else if !up && cell[k] > 0 {
                n[k] -= 1;
            } else {
                return None;
            }
            Some(self.index3(n))
        })
    }

    /// The voxel containing a point, if it lies in the grid.
    pub fn voxel_of(&self, p: [f64; 3]) -> Option<usize> {
        let mins = [self.x_min, self.y_min, self.z_min];
        let dims = [self.cols, self.rows, self.layers];
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - mins[k]) / self.side).floor();
            if f < 0.0 || f >= dims[k] as f64 {
                return None;
            }
            c[k] = f as usize;
        }
        Some(self.index3(c))
    }

    /// [low corner, high corner] of a voxel.
    pub fn bounds(&self, index: usize) -> [[f64; 3]; 2] {
        let c = self.cell(index);
        let mins = [self.x_min, self.y_min, self.z_min];
        let lo: [f64; 3] = std::array::from_fn(|k| mins[k] + c[k] as f64 * self.side);
        [lo, lo.map(|x| x + self.side)]
    }

    /// The tile containing a point, if it lies in the grid.
    pub fn tile_of(&self, x: f64, y: f64) -> Option<usize> {
        let c = ((x - self.x_min) / self.side).floor();
        let r = ((y - self.y_min) / self.side).floor();
        if c < 0.0 || r < 0.0 || c >= self.cols as f64 || r >= self.rows as f64 {
            return None;
        }
        Some(self.index(c as usize, r as usize))
    }

    /// [x0, y0, x1, y1] of a tile.
    pub fn rect(&self, index: usize) -> [f64; 4] {
        let (c, r) = self.col_row(index);
        tile_rect(self.x_min, self.y_min, self.side, c, r)
    }

    /// Distance from the base (the origin) to the nearest point of a tile.
    pub fn distance_from_base(&self, index: usize) -> f64 {
        let [x0, y0, x1, y1] = self.rect(index);
        let dx = 0.0f64.clamp(x0, x1);
        let dy = 0.0f64.clamp(y0, y1);
        (dx * dx + dy * dy).sqrt()
    }

    /// Active tiles some pose of an arm of total length `reach` can end in.
    pub fn within_reach(&self, reach: f64) -> Vec<bool> {
        (0..self.len())
            .map(|t| self.active[t] && self.distance_from_base(t) <= reach)
            .collect()
    }

    pub fn active_count(&self) -> usize {
        self.active.iter().filter(|&&a| a).count()
    }

    /// Active voxels whose box lies within `reach` of `centre` (a spatial arm's first
    /// joint, about which everything beyond it turns).
    pub fn voxels_within(&self, centre: [f64; 3], reach: f64) -> Vec<bool> {
        (0..self.len())
            .map(|v| {
                let [lo, hi] = self.bounds(v);
                self.active[v] && point_box_dist2(centre, lo, hi) <= reach * reach
            })
            .collect()
    }
}

/// Whether an obstacle overlaps the open box (lo, hi) with positive volume.
fn overlaps(o: &Shape, lo: [f64; 3], hi: [f64; 3]) -> bool {
    match o {
        Shape::Box(b) => (0..3).all(|k| b.lo()[k] < hi[k] && b.hi()[k] > lo[k]),
        Shape::Sphere(s) => point_box_dist2(s.center, lo, hi) < s.radius * s.radius,
        Shape::Capsule(c) => capsule_meets_box(c.a, c.b, c.radius, lo, hi),
    }
}

fn tile_rect(x_min: f64, y_min: f64, s: f64, c: usize, r: usize) -> [f64; 4] {
    let x0 = x_min + c as f64 * s;
    let y0 = y_min + r as f64 * s;
    [x0, y0, x0 + s, y0 + s]
}

/// Area of a convex polygon clipped to a rectangle (Sutherland-Hodgman).
pub fn clipped_area(poly: &[[f64; 2]], rect: [f64; 4]) -> f64 {
    let mut pts: Vec<[f64; 2]> = poly.to_vec();
    // Each half-plane as (axis, bound, keep_greater).
    for (axis, bound, greater) in [
        (0, rect[0], true),
        (0, rect[2], false),
        (1, rect[1], true),
        (1, rect[3], false),
    ] {
        let inside = |p: &[f64; 2]| {
            if greater {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut out = Vec::with_capacity(pts.len() + 2);
        for i in 0..pts.len() {
            let (a, b) = (pts[i], pts[(i + 1) % pts.len()]);
            let (ia, ib) = (inside(&a), inside(&b));
            if ia {
                out.push(a);
            }
            if ia != ib {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        pts = out;
        if pts.is_empty() {
            return 0.0;
        }
    }
    super::signed_area(&pts).abs()
}
