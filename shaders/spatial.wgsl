// One spatial sample, start to end: twin of src/sampling/spatial/kernel.rs (SpatialParams,
// draw, compose, turn_z, fk, voxel_of, outside_approach, below_floor, meets_obstacle,
// midpoint, self_contact, feasibility, clearance, fitness), the same functions under the same
// names, the same f32 operations in the same order: plain multiplies and adds, no fma()
// (capsule.wgsl says why). Joined after stream.wgsl, trig.wgsl and capsule.wgsl, with a
// header of the constants shared with the Rust (src/sampling/spatial/gpu.rs).

// Stands in for +infinity as the start of a min(), as f32::MAX does in the Rust.
const BIG: f32 = 3.40282347e38;

// Number of joints: a pipeline constant, so the joint loops unroll. stream.wgsl's
// draw_angles reads it under the planar kernel's name.
override N_LINKS: u32 = 7u;

struct Mat34 {
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
}

struct Pair {
    a: vec4<f32>,
    b: vec4<f32>,
}

// Twin of kernel.rs `SpatialParams` (uniform binding 0): keep the field order identical.
struct SpatialParams {
    n_joints: u32,
    n_boxes: u32,
    n_spheres: u32,
    n_capsules: u32,
    dims: vec3<u32>,
    flags: u32,
    origin: vec3<f32>,
    inv_voxel: f32,
    floor: f32,
    approach_cos: f32,
    clearance_cap: f32,
    w_sum: f32,
    w_min: f32,
    w_bend: f32,
    seed_lo: u32,
    seed_hi: u32,
    approach_axis: vec4<f32>,
    tool: vec4<f32>,
    allowed: array<vec4<u32>, MAX_CAPSULES_4>,
    radii: array<vec4<f32>, MAX_CAPSULES_4>,
    halves: array<vec4<f32>, MAX_CAPSULES_4>,
    limits: array<vec4<f32>, MAX_JOINTS_1>,
    bend: array<vec4<f32>, MAX_JOINTS_1>,
    origins: array<Mat34, MAX_JOINTS>,
    tip: Mat34,
    boxes: array<Pair, MAX_SPATIAL_OBSTACLES>,
    spheres: array<vec4<f32>, MAX_SPATIAL_OBSTACLES>,
    capsules: array<Pair, MAX_SPATIAL_OBSTACLES>,
}

// The probe's job: samples first .. first + count of `stream`.
struct SpatialJob {
    first_lo: u32,
    first_hi: u32,
    stream: u32,
    count: u32,
}

// Every output of one sample (twin of gpu.rs `SpatialProbeOut`).
struct SpatialProbeOut {
    verdict: u32,
    voxel: i32,
    fitness: f32,
    pad: u32,
    q: array<f32, MAX_LINKS>,
    end: vec4<f32>,
}

@group(0) @binding(0) var<uniform> params: SpatialParams;
@group(0) @binding(1) var<storage, read> active_voxels: array<u32>;
// The allowed boxes under refinement, n per voxel: (centre, half, lower, upper).
@group(0) @binding(2) var<storage, read> boxes: array<vec4<f32>>;
// The draw's source, one box per joint: the limits or a voxel's allowed box.
@group(0) @binding(3) var<storage, read> source: array<vec4<f32>>;
@group(0) @binding(4) var<uniform> job: SpatialJob;
@group(0) @binding(5) var<storage, read_write> probe_out: array<SpatialProbeOut>;

// The pose of the sample being finished: per-invocation state. `beta` is what
// stream.wgsl's draw_angles writes; q the angles; pts p_0..p_n, e.
var<private> beta: array<f32, MAX_LINKS>;
var<private> q: array<f32, MAX_JOINTS>;
var<private> pts: array<vec3<f32>, MAX_POINTS>;

// stream.wgsl's source of the draw: centre 0 and the source's half range (`draw` adds the
// centre after, as the Rust does).
fn source_box(src: i32, i: u32) -> vec4<f32> {
    return vec4<f32>(0.0, source[i].y, 0.0, 0.0);
}

fn radius(k: u32) -> f32 {
    return params.radii[k / 4u][k % 4u];
}

fn half(k: u32) -> f32 {
    return params.halves[k / 4u][k % 4u];
}

fn allowed(i: u32, j: u32) -> bool {
    return ((params.allowed[i / 4u][i % 4u] >> j) & 1u) == 1u;
}

fn n_obstacles() -> u32 {
    return params.n_boxes + params.n_spheres + params.n_capsules;
}

fn draw(stream: u32, index: vec2<u32>) {
    draw_angles(vec2<u32>(params.seed_lo, params.seed_hi), stream, index, 0);
    for (var i = 0u; i < N_LINKS; i++) {
        q[i] = beta[i] + source[i].x;
    }
}

fn mat_row(m: Mat34, a: u32) -> vec4<f32> {
    if a == 0u {
        return m.r0;
    }
    if a == 1u {
        return m.r1;
    }
    return m.r2;
}

// r · o: each sum in the order (0, 1, 2), then the translation.
fn compose(r: Mat34, o: Mat34) -> Mat34 {
    var out: Mat34;
    for (var a = 0u; a < 3u; a++) {
        let row = mat_row(r, a);
        var v = (row.x * o.r0 + row.y * o.r1) + row.z * o.r2;
        v.w = v.w + row.w;
        if a == 0u {
            out.r0 = v;
        } else if a == 1u {
            out.r1 = v;
        } else {
            out.r2 = v;
        }
    }
    return out;
}

fn turn_row(row: vec4<f32>, s: f32, c: f32) -> vec4<f32> {
    return vec4<f32>(c * row.x + s * row.y, c * row.y - s * row.x, row.z, row.w);
}

fn turn_z(m: Mat34, s: f32, c: f32) -> Mat34 {
    return Mat34(turn_row(m.r0, s, c), turn_row(m.r1, s, c), turn_row(m.r2, s, c));
}

fn fk() {
    pts[0] = vec3<f32>(0.0, 0.0, 0.0);
    var t = Mat34(
        vec4<f32>(1.0, 0.0, 0.0, 0.0),
        vec4<f32>(0.0, 1.0, 0.0, 0.0),
        vec4<f32>(0.0, 0.0, 1.0, 0.0),
    );
    for (var i = 0u; i < N_LINKS; i++) {
        t = compose(t, params.origins[i]);
        let sc = sin_cos_rounded(q[i]);
        t = turn_z(t, sc.x, sc.y);
        pts[i + 1u] = vec3<f32>(t.r0.w, t.r1.w, t.r2.w);
    }
    let tip = compose(t, params.tip);
    let tool = params.tool.xyz;
    pts[N_LINKS + 1u] = vec3<f32>(
        ((tip.r0.x * tool.x + tip.r0.y * tool.y) + tip.r0.z * tool.z) + tip.r0.w,
        ((tip.r1.x * tool.x + tip.r1.y * tool.y) + tip.r1.z * tool.z) + tip.r1.w,
        ((tip.r2.x * tool.x + tip.r2.y * tool.y) + tip.r2.z * tool.z) + tip.r2.w,
    );
}

fn voxel_of(e: vec3<f32>) -> i32 {
    let f = floor((e - params.origin) * params.inv_voxel);
    let dims = vec3<f32>(params.dims);
    if !all(f >= vec3<f32>(0.0)) || !all(f < dims) {
        return -1;
    }
    let c = vec3<i32>(f);
    return (c.z * i32(params.dims.y) + c.y) * i32(params.dims.x) + c.x;
}

fn outside_approach() -> bool {
    let d = pts[N_LINKS + 1u] - pts[N_LINKS];
    return dot3(d, params.approach_axis.xyz) < params.approach_cos * sqrt(dot3(d, d));
}

fn below_floor() -> bool {
    for (var k = 1u; k <= N_LINKS; k++) {
        if min(pts[k].z, pts[k + 1u].z) < params.floor + radius(k) {
            return true;
        }
    }
    return false;
}

fn meets_obstacle() -> bool {
    for (var k = 1u; k <= N_LINKS; k++) {
        let a = pts[k];
        let b = pts[k + 1u];
        let r = radius(k);
        for (var o = 0u; o < params.n_boxes; o++) {
            if capsule_meets_box(a, b, r, params.boxes[o].a.xyz, params.boxes[o].b.xyz) {
                return true;
            }
        }
        for (var o = 0u; o < params.n_spheres; o++) {
            let reach = r + params.spheres[o].w;
            if point_seg_dist2(params.spheres[o].xyz, a, b) < reach * reach {
                return true;
            }
        }
        for (var o = 0u; o < params.n_capsules; o++) {
            let reach = r + params.capsules[o].a.w;
            let d2 = seg_seg_dist2(a, b, params.capsules[o].a.xyz, params.capsules[o].b.xyz);
            if d2 < reach * reach {
                return true;
            }
        }
    }
    return false;
}

fn midpoint(k: u32) -> vec3<f32> {
    return (pts[k] + pts[k + 1u]) * 0.5;
}

fn self_contact() -> bool {
    for (var i = 0u; i <= N_LINKS; i++) {
        let mi = midpoint(i);
        for (var j = i + 2u; j <= N_LINKS; j++) {
            if allowed(i, j) {
                continue;
            }
            let reach = radius(i) + radius(j);
            let far = (half(i) + half(j)) + reach;
            let g = mi - midpoint(j);
            if dot3(g, g) >= far * far {
                continue;
            }
            let d2 = seg_seg_dist2(pts[i], pts[i + 1u], pts[j], pts[j + 1u]);
            if d2 < reach * reach {
                return true;
            }
        }
    }
    return false;
}

fn feasibility(voxel: i32) -> u32 {
    if voxel < 0 || active_voxels[voxel] == 0u {
        return AREA;
    }
    if (params.flags & FLAG_REFINE) != 0u {
        let first = u32(voxel) * N_LINKS;
        for (var i = 0u; i < N_LINKS; i++) {
            let b = boxes[first + i];
            if q[i] < b.z || q[i] > b.w {
                return REFINE;
            }
        }
    }
    if (params.flags & FLAG_APPROACH) != 0u && outside_approach() {
        return APPROACH;
    }
    if (params.flags & FLAG_FLOOR) != 0u && below_floor() {
        return FLOOR;
    }
    if meets_obstacle() {
        return OBSTACLE;
    }
    if (params.flags & FLAG_SELF) != 0u && self_contact() {
        return SELF_CONTACT;
    }
    return FEASIBLE;
}

fn clearance(x: vec3<f32>) -> f32 {
    var d = params.clearance_cap;
    for (var o = 0u; o < params.n_boxes; o++) {
        d = min(d, sqrt(point_box_dist2(x, params.boxes[o].a.xyz, params.boxes[o].b.xyz)));
    }
    for (var o = 0u; o < params.n_spheres; o++) {
        let g = x - params.spheres[o].xyz;
        d = min(d, max(sqrt(dot3(g, g)) - params.spheres[o].w, 0.0));
    }
    for (var o = 0u; o < params.n_capsules; o++) {
        let c = params.capsules[o];
        d = min(d, max(sqrt(point_seg_dist2(x, c.a.xyz, c.b.xyz)) - c.a.w, 0.0));
    }
    return d;
}

fn fitness() -> f32 {
    var sum = 0.0;
    var least = 0.0;
    if n_obstacles() > 0u {
        least = BIG;
        for (var k = 1u; k <= N_LINKS + 1u; k++) {
            let d = clearance(pts[k]);
            sum += d;
            least = min(least, d);
        }
    }
    var bend = 0.0;
    for (var i = 0u; i < N_LINKS; i++) {
        let u = (q[i] - params.bend[i].x) * params.bend[i].y;
        bend += u * u;
    }
    return (params.w_sum * sum + params.w_min * least) - params.w_bend * bend;
}

@compute @workgroup_size(64)
fn probe(@builtin(global_invocation_id) gid: vec3<u32>) {
    let i = gid.x;
    if i >= job.count {
        return;
    }
    let lo = job.first_lo + i;
    let hi = job.first_hi + select(0u, 1u, lo < job.first_lo);
    draw(job.stream, vec2<u32>(lo, hi));
    fk();
    let e = pts[N_LINKS + 1u];
    let voxel = voxel_of(e);
    let verdict = feasibility(voxel);
    var out: SpatialProbeOut;
    out.verdict = verdict;
    out.voxel = voxel;
    out.fitness = 0.0;
    if verdict == FEASIBLE {
        out.fitness = fitness();
    }
    for (var j = 0u; j < N_LINKS; j++) {
        out.q[j] = q[j];
    }
    out.end = vec4<f32>(e, 0.0);
    probe_out[i] = out;
}
