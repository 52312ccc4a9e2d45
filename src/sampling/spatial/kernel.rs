//! One spatial sample, start to end (SPEC 11): the CPU twin of `shaders/spatial.wgsl`,
//! function for function (`fk`, `voxel_of`, `feasibility`, `fitness`), same order of
//! operations, same f32 arithmetic. Every multiply-add rounds after the multiply and after
//! the add (no fma): lavapipe computes WGSL's fma() that way, so plain products and sums are
//! what both executors round identically. [`evaluate`] is the scalar reference the SIMD
//! sampler and the shader are both held to.

use crate::arm::{Rounded, sin_cos_by};
use crate::geometry::capsule::{
    V3, capsule_meets_box, dot3, point_box_dist2, point_seg_dist2, seg_seg_dist2, sub3,
};
use crate::sampling::kernel::JointBox;
use crate::sampling::stream::{draw_angles, seed_key};
use crate::scenario::Grid;
use crate::scenario::spatial::{
    MAX_CAPSULES, MAX_JOINTS, MAX_SPATIAL_OBSTACLES, Shape, SpatialScenario,
};

/// Points of a pose: p_0 (the base), p_1..p_n (the joints), e (the end point).
pub const MAX_POINTS: usize = MAX_JOINTS + 2;

/// Flag bits of [`SpatialParams::flags`].
pub const FLAG_FLOOR: u32 = 1;
pub const FLAG_APPROACH: u32 = 2;
pub const FLAG_REFINE: u32 = 4;
pub const FLAG_SELF: u32 = 8;

/// Verdicts in the order they are tested (cheapest rejection first), then the verdict of a
/// sample that passes them all; the codes are what the shader returns.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpatialVerdict {
    /// The end point outside the active voxels.
    Area = 2,
    /// Refinement: an angle outside the landing voxel's allowed box.
    Refine = 6,
    /// S5: the last link outside the approach cone.
    Approach = 5,
    /// S4: a capsule below the floor.
    Floor = 4,
    /// S3: a capsule meets an obstacle.
    Obstacle = 3,
    /// S2: two capsules at least two apart meet.
    SelfContact = 1,
    Feasible = 0,
}

impl SpatialVerdict {
    pub const ORDER: [SpatialVerdict; 7] = [
        SpatialVerdict::Area,
        SpatialVerdict::Refine,
        SpatialVerdict::Approach,
        SpatialVerdict::Floor,
        SpatialVerdict::Obstacle,
        SpatialVerdict::SelfContact,
        SpatialVerdict::Feasible,
    ];

    pub fn from_code(c: u32) -> Option<Self> {
        Self::ORDER.into_iter().find(|&v| v as u32 == c)
    }
}

/// The scenario as the spatial kernel sees it. Twin of `struct SpatialParams` in
/// `shaders/spatial.wgsl` (uniform binding 0); keep the field order identical.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct SpatialParams {
    pub n_joints: u32,
    pub n_boxes: u32,
    pub n_spheres: u32,
    pub n_capsules: u32,
    /// Voxels along x, y, z, and the flags.
    pub dims: [u32; 3],
    pub flags: u32,
    /// The grid's low corner, and 1 / voxel.
    pub origin: [f32; 3],
    pub inv_voxel: f32,
    pub floor: f32,
    /// cos of the approach cone's half angle.
    pub approach_cos: f32,
    pub clearance_cap: f32,
    pub w_sum: f32,
    pub w_min: f32,
    pub w_bend: f32,
    pub seed_lo: u32,
    pub seed_hi: u32,
    /// The approach axis (unit), w unused.
    pub approach_axis: [f32; 4],
    /// The tool point in the tip frame, w unused.
    pub tool: [f32; 4],
    /// Bit j of word i: capsules i and j may touch (S2 skips them).
    pub allowed: [[u32; 4]; MAX_CAPSULES / 4],
    pub radii: [[f32; 4]; MAX_CAPSULES / 4],
    /// Per capsule, at least half its segment's length (rigid: the same in every pose),
    /// with the f32 kinematics' rounding as margin: S2 skips a pair whose midpoints are
    /// farther apart than both halves and both radii.
    pub halves: [[f32; 4]; MAX_CAPSULES / 4],
    /// Per joint: (centre, half range, lower, upper) of the limits.
    pub limits: [JointBox; MAX_JOINTS + 1],
    /// Per joint: (mid-range, 1 / half range, 0, 0), for least bending.
    pub bend: [[f32; 4]; MAX_JOINTS + 1],
    /// Per joint, the origin in normal form: rows (r_0, r_1, r_2, t).
    pub origins: [[[f32; 4]; 3]; MAX_JOINTS],
    /// From the last joint's frame to the tip link, rows as in `origins`.
    pub tip: [[f32; 4]; 3],
    /// Boxes: (lo, hi), w unused.
    pub boxes: [[[f32; 4]; 2]; MAX_SPATIAL_OBSTACLES],
    /// Spheres: (centre, radius).
    pub spheres: [[f32; 4]; MAX_SPATIAL_OBSTACLES],
    /// Capsules: (a, radius), (b, 0).
    pub capsules: [[[f32; 4]; 2]; MAX_SPATIAL_OBSTACLES],
}

fn rows(f: &crate::arm::frame::Frame) -> [[f32; 4]; 3] {
    std::array::from_fn(|i| {
        [
            f.r[i][0] as f32,
            f.r[i][1] as f32,
            f.r[i][2] as f32,
            f.t[i] as f32,
        ]
    })
}

fn v4(p: [f64; 3], w: f64) -> [f32; 4] {
    [p[0] as f32, p[1] as f32, p[2] as f32, w as f32]
}

impl SpatialParams {
    pub fn new(s: &SpatialScenario, grid: &Grid, seed: u64) -> Self {
        let mut p: SpatialParams = bytemuck::Zeroable::zeroed();
        let n = s.n_joints();
        p.n_joints = n as u32;
        p.dims = [grid.cols, grid.rows, grid.layers].map(|d| d as u32);
        p.origin = [grid.x_min, grid.y_min, grid.z_min].map(|v| v as f32);
        p.inv_voxel = (1.0 / grid.side) as f32;
        let f = &s.file.feasibility;
        if let Some(z) = f.floor {
            p.flags |= FLAG_FLOOR;
            p.floor = z as f32;
        }
        if let Some(a) = f.approach {
            p.flags |= FLAG_APPROACH;
            let len = dot3(a.axis, a.axis).sqrt();
            p.approach_axis = v4(a.axis.map(|v| v / len), 0.0);
            p.approach_cos = a.within_deg.to_radians().cos() as f32;
        }
        if f.self_contact {
            p.flags |= FLAG_SELF;
        }
        let w = s.fitness();
        (p.w_sum, p.w_min, p.w_bend, p.clearance_cap) = (
            w.clearance_sum as f32,
            w.clearance_min as f32,
            w.least_bending as f32,
            w.clearance_cap as f32,
        );
        [p.seed_lo, p.seed_hi] = seed_key(seed);
        p.tool = v4(s.file.arm.tool_offset, 0.0);
        let rest = s.arm().points(&vec![0.0; n]);
        for i in 0..=n {
            p.radii[i / 4][i % 4] = s.radii[i] as f32;
            let half = crate::arm::spatial::dist(rest[i], rest[i + 1]) / 2.0;
            p.halves[i / 4][i % 4] = (half * (1.0 + 1e-5) + 1e-6) as f32;
            for j in 0..=n {
                if s.contact_allowed(i, j) {
                    p.allowed[i / 4][i % 4] |= 1 << j;
                }
            }
        }
        for (i, j) in s.chain.joints.iter().enumerate() {
            let [lo, hi] = s.limits[i];
            let (c, h) = ((lo + hi) / 2.0, (hi - lo) / 2.0);
            p.limits[i] = [c as f32, h as f32, lo as f32, hi as f32];
            p.bend[i] = [c as f32, (1.0 / h) as f32, 0.0, 0.0];
            p.origins[i] = rows(&j.origin);
        }
        p.tip = rows(&s.chain.tip);
        for o in &s.obstacles {
            match o {
                Shape::Box(b) => {
                    p.boxes[p.n_boxes as usize] = [v4(b.lo(), 0.0), v4(b.hi(), 0.0)];
                    p.n_boxes += 1;
                }
                Shape::Sphere(b) => {
                    p.spheres[p.n_spheres as usize] = v4(b.center, b.radius);
                    p.n_spheres += 1;
                }
                Shape::Capsule(c) => {
                    p.capsules[p.n_capsules as usize] = [v4(c.a, c.radius), v4(c.b, 0.0)];
                    p.n_capsules += 1;
                }
            }
        }
        p
    }

    pub fn n(&self) -> usize {
        self.n_joints as usize
    }

    pub fn radius(&self, k: usize) -> f32 {
        self.radii[k / 4][k % 4]
    }

    pub fn half(&self, k: usize) -> f32 {
        self.halves[k / 4][k % 4]
    }

    pub fn allowed(&self, i: usize, j: usize) -> bool {
        self.allowed[i / 4][i % 4] >> j & 1 == 1
    }

    pub fn key(&self) -> [u32; 2] {
        [self.seed_lo, self.seed_hi]
    }

    pub fn obstacles(&self) -> u32 {
        self.n_boxes + self.n_spheres + self.n_capsules
    }
}

/// A pose as the kernel computes it: the angles, and the points p_0..p_n, e.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialPose {
    pub q: [f32; MAX_JOINTS],
    pub p: [V3<f32>; MAX_POINTS],
}

/// r · o for 3x4 row blocks (rotation times rotation, rotation times translation plus
/// translation), each sum in the order (0, 1, 2) then the translation.
#[inline(always)]
pub fn compose(r: &[[f32; 4]; 3], o: &[[f32; 4]; 3]) -> [[f32; 4]; 3] {
    std::array::from_fn(|a| {
        let row = r[a];
        std::array::from_fn(|b| {
            let v = row[0] * o[0][b] + row[1] * o[1][b] + row[2] * o[2][b];
            if b == 3 { v + row[3] } else { v }
        })
    })
}

/// The rotation of `m` turned by (s, c) about its own z: columns 0 and 1 mixed.
#[inline(always)]
pub fn turn_z(m: &mut [[f32; 4]; 3], s: f32, c: f32) {
    for row in m.iter_mut() {
        let (x0, x1) = (row[0], row[1]);
        row[0] = c * x0 + s * x1;
        row[1] = c * x1 - s * x0;
    }
}

/// Forward kinematics (twin of `fk`): T_i = T_{i-1} · O_i · Rz(q_i), points p_1..p_n the
/// translations, e the tool point through the tip frame.
#[inline(always)]
pub fn fk(p: &SpatialParams, q: [f32; MAX_JOINTS]) -> SpatialPose {
    let n = p.n();
    let mut pose = SpatialPose {
        q,
        p: [[0.0; 3]; MAX_POINTS],
    };
    let mut t: [[f32; 4]; 3] = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ];
    for i in 0..n {
        t = compose(&t, &p.origins[i]);
        let (s, c) = sin_cos_by::<Rounded>(q[i]);
        turn_z(&mut t, s, c);
        pose.p[i + 1] = [t[0][3], t[1][3], t[2][3]];
    }
    let tip = compose(&t, &p.tip);
    let tool = [p.tool[0], p.tool[1], p.tool[2], 1.0];
    pose.p[n + 1] = std::array::from_fn(|a| {
        tip[a][0] * tool[0] + tip[a][1] * tool[1] + tip[a][2] * tool[2] + tip[a][3]
    });
    pose
}

/// Linear index of the voxel under `e`, or -1 outside the grid (twin of `voxel_of`).
#[inline(always)]
pub fn voxel_of(p: &SpatialParams, e: V3<f32>) -> i32 {
    let mut c = [0i32; 3];
    for k in 0..3 {
        let f = ((e[k] - p.origin[k]) * p.inv_voxel).floor();
        if !(f >= 0.0 && f < p.dims[k] as f32) {
            return -1;
        }
        c[k] = f as i32;
    }
    (c[2] * p.dims[1] as i32 + c[1]) * p.dims[0] as i32 + c[0]
}

/// S5: the last link, from p_n to e, within the cone about the axis.
#[inline(always)]
pub fn outside_approach(p: &SpatialParams, pose: &SpatialPose) -> bool {
    let n = p.n();
    let d = sub3(pose.p[n + 1], pose.p[n]);
    let axis = [p.approach_axis[0], p.approach_axis[1], p.approach_axis[2]];
    dot3(d, axis) < p.approach_cos * dot3(d, d).sqrt()
}

/// S4: a capsule but the base's dips below the floor.
#[inline(always)]
pub fn below_floor(p: &SpatialParams, pose: &SpatialPose) -> bool {
    for k in 1..=p.n() {
        if pose.p[k][2].min(pose.p[k + 1][2]) < p.floor + p.radius(k) {
            return true;
        }
    }
    false
}

/// S3: a moving capsule meets an obstacle.
#[inline(always)]
pub fn meets_obstacle(p: &SpatialParams, pose: &SpatialPose) -> bool {
    for k in 1..=p.n() {
        let (a, b, r) = (pose.p[k], pose.p[k + 1], p.radius(k));
        for o in &p.boxes[..p.n_boxes as usize] {
            let (lo, hi) = ([o[0][0], o[0][1], o[0][2]], [o[1][0], o[1][1], o[1][2]]);
            if capsule_meets_box(a, b, r, lo, hi) {
                return true;
            }
        }
        for o in &p.spheres[..p.n_spheres as usize] {
            let reach = r + o[3];
            if point_seg_dist2([o[0], o[1], o[2]], a, b) < reach * reach {
                return true;
            }
        }
        for o in &p.capsules[..p.n_capsules as usize] {
            let reach = r + o[0][3];
            let (c, d) = ([o[0][0], o[0][1], o[0][2]], [o[1][0], o[1][1], o[1][2]]);
            if seg_seg_dist2(a, b, c, d) < reach * reach {
                return true;
            }
        }
    }
    false
}

/// The midpoint of capsule k's segment.
#[inline(always)]
fn midpoint(pose: &SpatialPose, k: usize) -> V3<f32> {
    let (a, b) = (pose.p[k], pose.p[k + 1]);
    [
        (a[0] + b[0]) * 0.5,
        (a[1] + b[1]) * 0.5,
        (a[2] + b[2]) * 0.5,
    ]
}

/// S2: capsules i and j >= i + 2 that are not allowed to touch meet. A pair whose midpoints
/// lie farther apart than both half lengths and both radii cannot, and is skipped.
#[inline(always)]
pub fn self_contact(p: &SpatialParams, pose: &SpatialPose) -> bool {
    let n = p.n();
    for i in 0..=n {
        let mi = midpoint(pose, i);
        for j in i + 2..=n {
            if p.allowed(i, j) {
                continue;
            }
            let reach = p.radius(i) + p.radius(j);
            let far = p.half(i) + p.half(j) + reach;
            let g = sub3(mi, midpoint(pose, j));
            if dot3(g, g) >= far * far {
                continue;
            }
            let d2 = seg_seg_dist2(pose.p[i], pose.p[i + 1], pose.p[j], pose.p[j + 1]);
            if d2 < reach * reach {
                return true;
            }
        }
    }
    false
}

/// S1 is the draw's; the area, refinement box, S5, S4, S3, S2 in the order of
/// [`SpatialVerdict`] (twin of `feasibility`). `boxes` holds n [`JointBox`]es per voxel
/// and is read only with [`FLAG_REFINE`].
#[inline(always)]
pub fn feasibility(
    p: &SpatialParams,
    voxel: i32,
    pose: &SpatialPose,
    active: &[u32],
    boxes: &[JointBox],
) -> SpatialVerdict {
    let n = p.n();
    if voxel < 0 || active[voxel as usize] == 0 {
        return SpatialVerdict::Area;
    }
    if p.flags & FLAG_REFINE != 0 {
        let b = &boxes[voxel as usize * n..voxel as usize * n + n];
        for i in 0..n {
            if pose.q[i] < b[i][2] || pose.q[i] > b[i][3] {
                return SpatialVerdict::Refine;
            }
        }
    }
    if p.flags & FLAG_APPROACH != 0 && outside_approach(p, pose) {
        return SpatialVerdict::Approach;
    }
    if p.flags & FLAG_FLOOR != 0 && below_floor(p, pose) {
        return SpatialVerdict::Floor;
    }
    if meets_obstacle(p, pose) {
        return SpatialVerdict::Obstacle;
    }
    if p.flags & FLAG_SELF != 0 && self_contact(p, pose) {
        return SpatialVerdict::SelfContact;
    }
    SpatialVerdict::Feasible
}

/// The clearance of a point: its distance to the nearest obstacle, at most the cap.
#[inline(always)]
pub fn clearance(p: &SpatialParams, x: V3<f32>) -> f32 {
    let mut d = p.clearance_cap;
    for o in &p.boxes[..p.n_boxes as usize] {
        let (lo, hi) = ([o[0][0], o[0][1], o[0][2]], [o[1][0], o[1][1], o[1][2]]);
        d = d.min(point_box_dist2(x, lo, hi).sqrt());
    }
    for o in &p.spheres[..p.n_spheres as usize] {
        let g = sub3(x, [o[0], o[1], o[2]]);
        d = d.min((dot3(g, g).sqrt() - o[3]).max(0.0));
    }
    for o in &p.capsules[..p.n_capsules as usize] {
        let (a, b) = ([o[0][0], o[0][1], o[0][2]], [o[1][0], o[1][1], o[1][2]]);
        d = d.min((point_seg_dist2(x, a, b).sqrt() - o[0][3]).max(0.0));
    }
    d
}

/// Weighted fitness, higher is better (twin of `fitness`): the clearances of p_1..p_n and
/// e, summed and least, and least bending from mid-range in units of each half range.
#[inline(always)]
pub fn fitness(p: &SpatialParams, pose: &SpatialPose) -> f32 {
    let n = p.n();
    let (mut sum, mut min) = (0.0f32, 0.0f32);
    if p.obstacles() > 0 {
        min = f32::MAX;
        for k in 1..=n + 1 {
            let d = clearance(p, pose.p[k]);
            sum += d;
            min = min.min(d);
        }
    }
    let mut bend = 0.0f32;
    for i in 0..n {
        let u = (pose.q[i] - p.bend[i][0]) * p.bend[i][1];
        bend += u * u;
    }
    p.w_sum * sum + p.w_min * min - p.w_bend * bend
}

/// What [`evaluate`] computes of one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialOutcome {
    pub pose: SpatialPose,
    pub voxel: i32,
    pub verdict: SpatialVerdict,
    /// Computed only for feasible samples, else 0.
    pub fitness: f32,
}

/// The angles of a sample inside `src` (a [`JointBox`] per joint): the stream's draw about
/// 0, then the centre added, so that each rounding is a plain one on every executor.
#[inline(always)]
pub fn draw(p: &SpatialParams, stream: u32, index: u64, src: &[JointBox]) -> [f32; MAX_JOINTS] {
    let n = p.n();
    let zero = [0.0f32; MAX_JOINTS];
    let half: [f32; MAX_JOINTS] = std::array::from_fn(|i| if i < n { src[i][1] } else { 0.0 });
    let mut q = [0.0f32; MAX_JOINTS];
    draw_angles(p.key(), stream, index, &zero[..n], &half[..n], &mut q[..n]);
    for i in 0..n {
        q[i] += src[i][0];
    }
    q
}

/// The whole kernel for one sample: the scalar reference every executor is tested against.
/// `src` is the joint limits (`p.limits`) or a voxel's allowed box.
pub fn evaluate(
    p: &SpatialParams,
    stream: u32,
    index: u64,
    src: &[JointBox],
    active: &[u32],
    boxes: &[JointBox],
) -> SpatialOutcome {
    let pose = fk(p, draw(p, stream, index, src));
    let voxel = voxel_of(p, pose.p[p.n() + 1]);
    let verdict = feasibility(p, voxel, &pose, active, boxes);
    let fitness = if verdict == SpatialVerdict::Feasible {
        fitness(p, &pose)
    } else {
        0.0
    };
    SpatialOutcome {
        pose,
        voxel,
        verdict,
        fitness,
    }
}
