//! One sample, start to end: the CPU twin of `shaders/kernel.wgsl`, function for function
//! (`fk`, `tile_of`, `feasibility`, `fitness`; `draw_angles` is `stream.rs`'s), same order
//! of operations, same f32 arithmetic. [`evaluate`] is the scalar reference: the SIMD
//! sampler in `cpu.rs` and the GPU kernel are both checked against it, and so is
//! [`arm_meets_polygon`], the shader's restructured F3, here on any machine.

use crate::arm;
use crate::geometry::{
    AboveBox, Edge, P2, distance2_to_segment, orient, point_in_convex_polygon,
    segment_meets_polygon, segments_intersect,
};
use crate::scenario::{Grid, MAX_LINKS, MAX_VERTICES, Scenario};

pub use super::stream::{draw_angles, seed_key};

pub const MAX_POLYGONS: usize = crate::scenario::MAX_OBSTACLES;
/// Room for the padded edges: polygons times the most edges of one, at most 376 for 16
/// polygons of 64 vertices in all (one 34-gon and ten triangles).
pub const MAX_EDGES: usize = 384;

/// Flag bits of [`Params::flags`].
pub const FLAG_F4: u32 = 1;
pub const FLAG_F5: u32 = 2;
pub const FLAG_F6: u32 = 4;

/// Feasibility verdicts, in the order they are tested (cheapest rejection first), then the
/// verdict of a sample that passes them all. The codes are what the shader returns (its
/// constants are generated from these).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// F2: end point outside the active tiles.
    Area = 2,
    /// F5: the last two joints could not readjust the position.
    Readjust = 5,
    /// F6: an angle outside the landing tile's allowed box.
    Refine = 6,
    /// F4: above an obstacle, not approaching from above.
    Approach = 4,
    /// F3: a joint inside or a link through an obstacle.
    Obstacle = 3,
    /// F1: two non-adjacent links intersect.
    SelfCrossing = 1,
    Feasible = 0,
}

impl Verdict {
    /// Every verdict in the order [`feasibility`] reaches it: a sample gets the first test
    /// it fails, `Feasible` if none.
    pub const ORDER: [Verdict; 7] = [
        Verdict::Area,
        Verdict::Readjust,
        Verdict::Refine,
        Verdict::Approach,
        Verdict::Obstacle,
        Verdict::SelfCrossing,
        Verdict::Feasible,
    ];

    /// The verdict's place in [`Verdict::ORDER`]: of two executors' verdicts on a sample,
    /// the earlier one names the test they disagree on.
    pub fn stage(self) -> usize {
        Self::ORDER
            .iter()
            .position(|&v| v == self)
            .expect("every verdict is in ORDER")
    }

    /// The verdict of a code the shader returned; None for a code no verdict has (a
    /// corrupted readback, or a shader out of step with this enum).
    pub fn from_code(c: u32) -> Option<Self> {
        Self::ORDER.into_iter().find(|&v| v as u32 == c)
    }

    /// The name of the verdict's constant in the shader: `SELF_CROSSING` for
    /// `SelfCrossing`.
    pub fn constant_name(self) -> String {
        constant_name(&format!("{self:?}"))
    }
}

/// A Rust variant's name as a shader constant's: `SELF_CROSSING` for `SelfCrossing`.
pub fn constant_name(variant: &str) -> String {
    let mut name = String::new();
    for (i, ch) in variant.chars().enumerate() {
        if ch.is_ascii_uppercase() && i > 0 {
            name.push('_');
        }
        name.push(ch.to_ascii_uppercase());
    }
    name
}

/// The scenario as the kernel sees it. Twin of `struct Params` in `shaders/kernel.wgsl`
/// (uniform binding 0); keep the field order identical.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Params {
    pub n_links: u32,
    pub n_polygons: u32,
    pub cols: u32,
    pub rows: u32,
    pub x_min: f32,
    pub y_min: f32,
    pub inv_tile: f32,
    pub flags: u32,
    pub w_sum: f32,
    pub w_min: f32,
    pub w_bend: f32,
    /// F5: smallest allowed |beta_n|.
    pub f5_min_last: f32,
    /// F5: largest allowed |beta_{n-1}|.
    pub f5_max_prev: f32,
    pub seed_lo: u32,
    pub seed_hi: u32,
    /// Edges per polygon: polygon k holds edges [k * E, k * E + E), E the most edges of any
    /// polygon, a shorter one repeating its last edge (which changes no test: inside is all
    /// edges, crossing and distance any edge), so the shader's edge loops have one trip
    /// count (its POLY_EDGES).
    pub poly_edges: u32,
    pub links: [[f32; 4]; MAX_LINKS / 4],
    pub limits: [[f32; 4]; MAX_LINKS / 4],
    /// (x_lo, x_hi, top, 0) per polygon, for F4: its [`AboveBox`].
    pub above: [[f32; 4]; MAX_POLYGONS],
    pub edges: [Edge; MAX_EDGES],
}

/// A tile's allowed box for refinement: per joint (center, half, lo, hi). Twin of the
/// `vec4<f32>` elements of the `boxes` storage binding.
pub type JointBox = [f32; 4];

/// The boxes of a tile's allowed joint ranges [lo, hi], one per joint: (center, half, lo,
/// hi).
pub fn joint_boxes(ranges: &[[f32; 2]]) -> impl Iterator<Item = JointBox> + '_ {
    ranges
        .iter()
        .map(|&[lo, hi]| [(lo + hi) / 2.0, (hi - lo) / 2.0, lo, hi])
}

/// A box F6 rejects everything in (lo > hi).
pub const EMPTY_BOX: JointBox = [0.0, 0.0, 1.0, -1.0];

/// The boxes of every tile, n per tile, from each tile's first n ranges; tiles without
/// ranges (never reached) get empty boxes, so F6 rejects everything that lands there.
pub fn allowed_boxes<R: AsRef<[[f32; 2]]>>(ranges: &[Option<R>], n: usize) -> Vec<JointBox> {
    let mut boxes = Vec::with_capacity(ranges.len() * n);
    for r in ranges {
        match r {
            Some(r) => boxes.extend(joint_boxes(&r.as_ref()[..n])),
            None => boxes.extend(std::iter::repeat_n(EMPTY_BOX, n)),
        }
    }
    boxes
}

impl Params {
    pub fn new(s: &Scenario, grid: &Grid, seed: u64) -> Self {
        let mut p: Params = bytemuck::Zeroable::zeroed();
        let n = s.n_links();
        p.n_links = n as u32;
        p.cols = grid.cols as u32;
        p.rows = grid.rows as u32;
        p.x_min = grid.x_min as f32;
        p.y_min = grid.y_min as f32;
        p.inv_tile = (1.0 / grid.side) as f32;
        let f = &s.feasibility;
        let limits = s.limits_rad();
        if f.approach_from_above && !s.obstacles.is_empty() {
            p.flags |= FLAG_F4;
        }
        if f.readjustment {
            p.flags |= FLAG_F5;
            let m = f.readjustment_margin_deg.to_radians();
            p.f5_min_last = m as f32;
            p.f5_max_prev = (limits[n - 2] - m) as f32;
        }
        let w = s.fitness();
        (p.w_sum, p.w_min, p.w_bend) = (
            w.clearance_sum as f32,
            w.clearance_min as f32,
            w.least_bending as f32,
        );
        [p.seed_lo, p.seed_hi] = seed_key(seed);
        for i in 0..n {
            p.links[i / 4][i % 4] = s.arm.links[i] as f32;
            p.limits[i / 4][i % 4] = limits[i] as f32;
        }
        let polygons = s.polygons();
        let per = polygons.iter().map(|v| v.len()).max().unwrap_or(0);
        debug_assert!(polygons.len() * per <= MAX_EDGES && per <= MAX_VERTICES);
        for (k, poly) in polygons.iter().enumerate() {
            let mut edges = Edge::polygon(poly);
            edges.resize(per, *edges.last().expect("validated: at least 3 vertices"));
            let first = k * per;
            let a = AboveBox::of(poly);
            p.above[k] = [a.x_lo as f32, a.x_hi as f32, a.top as f32, 0.0];
            p.edges[first..first + per].copy_from_slice(&edges);
        }
        p.n_polygons = s.obstacles.len() as u32;
        p.poly_edges = per as u32;
        p
    }

    pub fn n(&self) -> usize {
        self.n_links as usize
    }

    pub fn link(&self, i: usize) -> f32 {
        self.links[i / 4][i % 4]
    }

    pub fn limit(&self, i: usize) -> f32 {
        self.limits[i / 4][i % 4]
    }

    pub fn key(&self) -> [u32; 2] {
        [self.seed_lo, self.seed_hi]
    }

    pub fn polygon(&self, k: usize) -> &[Edge] {
        let e = self.poly_edges as usize;
        &self.edges[k * e..k * e + e]
    }

    fn links_vec(&self) -> [f32; MAX_LINKS] {
        std::array::from_fn(|i| if i < self.n() { self.link(i) } else { 0.0 })
    }
}

/// A pose as the kernel computes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub beta: [f32; MAX_LINKS],
    /// p_1..p_n
    pub px: [f32; MAX_LINKS],
    pub py: [f32; MAX_LINKS],
}

/// Forward kinematics (twin of `fk`).
#[inline(always)]
pub fn fk(p: &Params, beta: [f32; MAX_LINKS]) -> Pose {
    let n = p.n();
    let mut pose = Pose {
        beta,
        px: [0.0; MAX_LINKS],
        py: [0.0; MAX_LINKS],
    };
    let links = p.links_vec();
    arm::forward_f32(
        &links[..n],
        &beta[..n],
        &mut pose.px[..n],
        &mut pose.py[..n],
    );
    pose
}

/// Linear index of the tile under (x, y), or -1 outside the grid (twin of `tile_of`).
/// Multiplying by the reciprocal side, not dividing, keeps it correctly rounded on GPUs.
#[inline(always)]
pub fn tile_of(p: &Params, x: f32, y: f32) -> i32 {
    let c = ((x - p.x_min) * p.inv_tile).floor();
    let r = ((y - p.y_min) * p.inv_tile).floor();
    if c >= 0.0 && r >= 0.0 && c < p.cols as f32 && r < p.rows as f32 {
        r as i32 * p.cols as i32 + c as i32
    } else {
        -1
    }
}

/// Point i of the chain: p_0 is the base at the origin.
#[inline(always)]
fn joint(pose: &Pose, i: usize) -> P2 {
    if i == 0 {
        [0.0, 0.0]
    } else {
        [pose.px[i - 1], pose.py[i - 1]]
    }
}

/// F1 to F6 in the order of [`Verdict`] (twin of `feasibility`). `tile` is `tile_of` the
/// end point; `active[t]` is non-zero for active tiles; `boxes` holds n [`JointBox`]es per
/// tile and is read only when F6 is on.
#[inline(always)]
pub fn feasibility(
    p: &Params,
    tile: i32,
    pose: &Pose,
    active: &[u32],
    boxes: &[JointBox],
) -> Verdict {
    let v = feasibility_but_self_crossing(p, tile, pose, active, boxes);
    if v != Verdict::Feasible {
        return v;
    }
    if self_crossing(p, pose) {
        return Verdict::SelfCrossing;
    }
    Verdict::Feasible
}

/// Every test of [`feasibility`] but the last, F1 (twin of `feasibility_but_self_crossing`):
/// the GPU runs F1 and the fitness in a pass of their own over the survivors of these.
#[inline(always)]
fn feasibility_but_self_crossing(
    p: &Params,
    tile: i32,
    pose: &Pose,
    active: &[u32],
    boxes: &[JointBox],
) -> Verdict {
    let n = p.n();
    if tile < 0 || active[tile as usize] == 0 {
        return Verdict::Area;
    }
    if p.flags & FLAG_F5 != 0
        && (pose.beta[n - 1].abs() < p.f5_min_last || pose.beta[n - 2].abs() > p.f5_max_prev)
    {
        return Verdict::Readjust;
    }
    if p.flags & FLAG_F6 != 0 {
        let b = &boxes[tile as usize * n..tile as usize * n + n];
        for i in 0..n {
            if pose.beta[i] < b[i][2] || pose.beta[i] > b[i][3] {
                return Verdict::Refine;
            }
        }
    }
    let end = joint(pose, n);
    if p.flags & FLAG_F4 != 0 {
        for k in 0..p.n_polygons as usize {
            let [lo, hi, top, _] = p.above[k];
            if end[0] >= lo && end[0] <= hi && end[1] > top && joint(pose, n - 1)[1] <= end[1] {
                return Verdict::Approach;
            }
        }
    }
    for k in 0..p.n_polygons as usize {
        let edges = p.polygon(k);
        for i in 0..=n {
            if point_in_convex_polygon(joint(pose, i), edges) {
                return Verdict::Obstacle;
            }
        }
        for i in 0..n {
            if segment_meets_polygon(joint(pose, i), joint(pose, i + 1), edges) {
                return Verdict::Obstacle;
            }
        }
    }
    Verdict::Feasible
}

/// F3 against polygon k for the whole arm, as the shader computes it (twin of
/// `arm_meets_polygon`): edge by edge for all joints at once, as bit masks, which keeps a
/// GPU's loops unrolled and its joints in registers. Bit i of an edge's mask is set when
/// p_i lies strictly outside the edge's line: p_i is inside when no edge sets it, and link i
/// is apart from the polygon when one edge sets bits i and i + 1, or every vertex lies
/// strictly on one side of the link's line. The orientations are those of
/// [`point_in_convex_polygon`] and [`segment_meets_polygon`], which [`feasibility`] uses, so
/// the verdict is the same (a test holds it to them).
pub fn arm_meets_polygon(p: &Params, pose: &Pose, k: usize) -> bool {
    let n = p.n();
    let edges = p.polygon(k);
    let (mut outside, mut apart) = (0u32, 0u32);
    for e in edges {
        let mut out = 0u32;
        for i in 0..=n {
            if orient(e.a, e.b, joint(pose, i)) < 0.0 {
                out |= 1 << i;
            }
        }
        outside |= out;
        apart |= out & (out >> 1);
    }
    let mut hit = outside != (2u32 << n) - 1;
    for i in 0..n {
        let (mut left, mut right) = (true, true);
        for e in edges {
            let o = orient(joint(pose, i), joint(pose, i + 1), e.a);
            left &= o > 0.0;
            right &= o < 0.0;
        }
        hit |= (apart >> i) & 1 == 0 && !(left || right);
    }
    hit
}

/// F1: does link i cross a link j >= i + 2 (twin of `self_crossing`)?
#[inline(always)]
pub fn self_crossing(p: &Params, pose: &Pose) -> bool {
    let n = p.n();
    for i in 0..n {
        for j in i + 2..n {
            if segments_intersect(
                joint(pose, i),
                joint(pose, i + 1),
                joint(pose, j),
                joint(pose, j + 1),
                0.0,
            ) {
                return true;
            }
        }
    }
    false
}

/// Weighted fitness, higher is better (twin of `fitness`), of a feasible pose: F3 keeps every
/// joint outside every polygon, so a joint's clearance is its least distance to any edge.
/// The least squared distance, then one square root: the same bits as the least of the
/// roots (sqrt is correctly rounded, so monotone), and one root per joint, not per edge.
#[inline(always)]
pub fn fitness(p: &Params, pose: &Pose) -> f32 {
    let n = p.n();
    let (mut sum, mut min) = (0.0f32, 0.0f32);
    if p.n_polygons > 0 {
        min = f32::INFINITY;
        for i in 1..=n {
            let mut d2 = f32::INFINITY;
            for k in 0..p.n_polygons as usize {
                for e in p.polygon(k) {
                    d2 = d2.min(distance2_to_segment(joint(pose, i), e));
                }
            }
            let d = d2.sqrt();
            sum += d;
            min = min.min(d);
        }
    }
    let mut bend = 0.0f32;
    for i in 0..n {
        bend = pose.beta[i].mul_add(pose.beta[i], bend);
    }
    let f = p.w_sum * sum;
    let f = p.w_min.mul_add(min, f);
    (-p.w_bend).mul_add(bend, f)
}

/// Where a sample's angles come from: the joint limits, or a tile's allowed box.
#[derive(Clone, Copy, Debug)]
pub enum Source<'a> {
    Limits,
    Box(&'a [JointBox]),
}

/// What [`evaluate`] computes of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleOutcome {
    pub pose: Pose,
    pub tile: i32,
    pub verdict: Verdict,
    /// Computed only for feasible samples, else 0.
    pub fitness: f32,
}

/// The whole kernel for one sample: the scalar reference every executor is tested against.
pub fn evaluate(
    p: &Params,
    stream: u32,
    index: u64,
    source: Source,
    active: &[u32],
    boxes: &[JointBox],
) -> SampleOutcome {
    let n = p.n();
    let (mut center, mut half) = ([0.0f32; MAX_LINKS], [0.0f32; MAX_LINKS]);
    for i in 0..n {
        (center[i], half[i]) = match source {
            Source::Limits => (0.0, p.limit(i)),
            Source::Box(b) => (b[i][0], b[i][1]),
        };
    }
    let mut beta = [0.0f32; MAX_LINKS];
    draw_angles(
        p.key(),
        stream,
        index,
        &center[..n],
        &half[..n],
        &mut beta[..n],
    );
    let pose = fk(p, beta);
    let tile = tile_of(p, pose.px[n - 1], pose.py[n - 1]);
    let verdict = feasibility(p, tile, &pose, active, boxes);
    let fitness = if verdict == Verdict::Feasible {
        fitness(p, &pose)
    } else {
        0.0
    };
    SampleOutcome {
        pose,
        tile,
        verdict,
        fitness,
    }
}

#[cfg(test)]
mod tests;
