//! The voxel grid of a spatial scenario's area and its active mask (SPEC 11): cubes of side
//! `voxel` from the area's low corner, x fastest, then y, then z.

use super::{Shape, SpatialScenario};
use crate::geometry::capsule::{capsule_meets_box, point_box_dist2};

#[derive(Clone, Debug, PartialEq)]
pub struct VoxelGrid {
    pub min: [f64; 3],
    pub side: f64,
    /// Voxels along x, y and z.
    pub dims: [usize; 3],
    /// Index = (z * ny + y) * nx + x.
    pub active: Vec<bool>,
}

/// Tolerance for "the voxel lies inside the region" on voxel-aligned coordinates.
const ALIGN_EPS: f64 = 1e-9;

impl VoxelGrid {
    pub fn new(s: &SpatialScenario) -> Self {
        let a = &s.file.area;
        let ranges = [a.x, a.y, a.z];
        let dims =
            ranges.map(|[lo, hi]| (((hi - lo) / a.voxel) - ALIGN_EPS).ceil().max(1.0) as usize);
        let mut g = VoxelGrid {
            min: ranges.map(|r| r[0]),
            side: a.voxel,
            dims,
            active: Vec::new(),
        };
        let region = s.file.active.unwrap_or(super::Cuboid {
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

    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn index(&self, c: [usize; 3]) -> usize {
        (c[2] * self.dims[1] + c[1]) * self.dims[0] + c[0]
    }

    pub fn cell(&self, v: usize) -> [usize; 3] {
        let [nx, ny, _] = self.dims;
        [v % nx, (v / nx) % ny, v / (nx * ny)]
    }

    /// The voxel containing a point, if it lies in the grid.
    pub fn voxel_of(&self, p: [f64; 3]) -> Option<usize> {
        let mut c = [0usize; 3];
        for k in 0..3 {
            let f = ((p[k] - self.min[k]) / self.side).floor();
            if f < 0.0 || f >= self.dims[k] as f64 {
                return None;
            }
            c[k] = f as usize;
        }
        Some(self.index(c))
    }

    /// [low corner, high corner] of a voxel.
    pub fn bounds(&self, v: usize) -> [[f64; 3]; 2] {
        let c = self.cell(v);
        let lo: [f64; 3] = std::array::from_fn(|k| self.min[k] + c[k] as f64 * self.side);
        [lo, lo.map(|x| x + self.side)]
    }

    /// The face neighbours of a voxel: -x, +x, -y, +y, -z, +z where they exist.
    pub fn neighbours(&self, v: usize) -> impl Iterator<Item = usize> + '_ {
        let c = self.cell(v);
        (0..6).filter_map(move |d| {
            let (k, up) = (d / 2, d % 2 == 1);
            let mut n = c;
            if up {
                (c[k] + 1 < self.dims[k]).then(|| n[k] = c[k] + 1)?;
            } else {
                (c[k] > 0).then(|| n[k] = c[k] - 1)?;
            }
            Some(self.index(n))
        })
    }

    pub fn active_count(&self) -> usize {
        self.active.iter().filter(|&&a| a).count()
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
