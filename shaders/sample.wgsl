// The sampling kernel. Twin of src/sampling/stream.rs (the random stream), src/arm.rs
// (sin_cos, forward_f32), src/geometry.rs (predicates) and src/sampling/kernel.rs (fk,
// tile_of, feasibility, fitness, evaluate): the same functions under the same names, the
// same f32 operations in the same order. Every multiply-add is an explicit fma(): a bare
// a * b + c may be contracted by a GPU compiler, which the Rust never does. (WGSL does not
// promise that fma() is fused: lavapipe of Mesa 22 rounds the product and the sum apart,
// so its poses differ from the CPU's in the last bits.) No round(): WGSL's is ties-to-even,
// the Rust floors fma(a, 2/pi, 0.5).
//
// Shaped for SIMD lanes (a GPU's warp, lavapipe's AVX vector), none of it changing a value:
// - Three passes, each over the survivors of the last, so that lanes stay busy. `sample`
//   draws every sample and marks, one bit each, those whose end point falls in an active
//   tile (no atomics, no scattered writes); `finish_landed` lists the marked samples of its
//   workgroup, counts them and runs every test but F1 on those only, listing the survivors;
//   `finish_survivors` runs F1 and the fitness on the survivors (a quarter of the landed in
//   the obstacle scenario). (lavapipe runs the code of a branch even when no lane takes it,
//   and a GPU's warp waits for its slowest lane.)
// - `sample` draws four samples a trip: their long chains of dependent operations (the
//   stream's rounds, the running angle) interleave.
// - The pose lives in private variables, not passed by value (which copies it per call).
// - Every loop has a trip count fixed when the pipeline is built (the override constants
//   N_LINKS, N_POLYGONS, POLY_EDGES), so the compiler unrolls it: the joints stay in
//   registers and every edge is read from a constant address. A loop it cannot unroll
//   turns the pose into memory, gathered lane by lane. (Hence F1's one call per link.)
// - Predicates combine with the non-short-circuit `&`, `|` (the Rust's `&&`, `||` give the
//   same results); each feasibility stage tests all its cases before its one early return;
//   sin_cos picks its quadrant with select().
//
// Entry points: `sample`, `finish_landed` and `finish_survivors` (production: counts per
// tile and an atomic append of the candidates that can still enter a pool), `probe` (every
// output of every sample, for the parity tests).

const MAX_LINKS: u32 = 16u;
const MAX_POLYGONS: u32 = 16u;
const MAX_VERTICES: u32 = 64u;
// Padded edges: MAX_POLYGONS polygons of the most edges of one (kernel.rs MAX_EDGES).
const MAX_EDGES: u32 = 384u;

// Flag bits of Params.flags (kernel.rs FLAG_*).
const FLAG_F4: u32 = 1u;
const FLAG_F5: u32 = 2u;
const FLAG_F6: u32 = 4u;

// Verdict codes (kernel.rs Verdict), in the order they are tested.
const FEASIBLE: u32 = 0u;
const AREA: u32 = 2u;
const READJUST: u32 = 5u;
const REFINE: u32 = 6u;
const APPROACH: u32 = 4u;
const OBSTACLE: u32 = 3u;
const SELF_CROSSING: u32 = 1u;

// Stands in for +infinity as the start of a min(): WGSL has no infinite literal. Every
// distance is finite and smaller, so min(BIG, d) = d = min(inf, d), bit for bit.
const BIG: f32 = 3.40282347e38;

// Number of links: a pipeline constant, so the driver unrolls the joint loops and keeps the
// pose in registers.
override N_LINKS: u32 = 7u;
// Params.n_polygons and Params.poly_edges (polygon k's edges are
// params.edges[k * POLY_EDGES ..][.. POLY_EDGES], the shorter ones padded by repeating an
// edge): pipeline constants too, so the edge loops unroll.
override N_POLYGONS: u32 = 1u;
override POLY_EDGES: u32 = 4u;
// Angles from the boxes of `sources` (refinement) rather than the joint limits: a pipeline
// constant too, so neither kind of dispatch pays for the other's branch.
override BOXES: bool = false;

// Tiles whose landed counts a workgroup accumulates in shared memory before one flush; larger
// grids count straight into the storage buffer.
const WG_TILES: u32 = 2048u;
const WG_SIZE: u32 = 64u;
// Samples per invocation of a dispatch (Job.iters) at most, in 32-bit mask words.
const MAX_MASK_WORDS: u32 = 16u;

// Twin of geometry.rs `Edge` (32 bytes).
struct Edge {
    a: vec2<f32>,
    b: vec2<f32>,
    d: vec2<f32>,
    inv_len2: f32,
    _pad: f32,
}

// Twin of kernel.rs `Params` (uniform binding 0): keep the field order identical.
struct Params {
    n_links: u32,
    n_polygons: u32,
    cols: u32,
    rows: u32,
    x_min: f32,
    y_min: f32,
    inv_tile: f32,
    flags: u32,
    w_sum: f32,
    w_min: f32,
    w_bend: f32,
    f5_min_last: f32,
    f5_max_prev: f32,
    seed_lo: u32,
    seed_hi: u32,
    // The shader reads the pipeline constant POLY_EDGES instead.
    poly_edges: u32,
    links: array<vec4<f32>, 4>,
    limits: array<vec4<f32>, 4>,
    above: array<vec4<f32>, 16>,
    edges: array<Edge, MAX_EDGES>,
}

// Twin of gpu.rs `Job`: one dispatch's share of a batch (uniform binding 1, dynamic offset).
struct Job {
    stream: u32,
    // 0: angles from the joint limits, key index = first + v.
    // 1: angles from the boxes of `sources`, sample v is j = offset + v of source
    //    source_first + (offset + v) / per_tile; key index = tile * per_tile + j.
    // The pipeline constant BOXES says the same to the shader.
    boxes: u32,
    first_lo: u32,
    first_hi: u32,
    source_first: u32,
    offset: u32,
    per_tile: u32,
    count: u32,
    // Samples per invocation: ceil(count / invocations of the dispatch).
    iters: u32,
    // Where this dispatch's (landed, feasible) pairs start in `counts`.
    counts_base: u32,
    // Capacity of `candidates`.
    cap: u32,
    // The dispatch's number within its submit, returned above the tile's 24 bits.
    tag: u32,
    // The columns and rows (inclusive) holding every active tile: pass 1 reads
    // `active_tiles` only for samples that land inside.
    col_lo: u32,
    col_hi: u32,
    row_lo: u32,
    row_hi: u32,
    // Where the survivors' regions start in `landed` (its second half).
    survivors_at: u32,
    _pad1: u32,
    _pad2: u32,
    _pad3: u32,
}

// Twin of gpu.rs `GpuCandidate`: what comes back of a sample that may enter a pool.
struct Candidate {
    // The tile in the low 24 bits, the dispatch's tag above.
    tile: u32,
    fitness: f32,
    index_lo: u32,
    index_hi: u32,
}

// Twin of gpu.rs `ProbeOut`: every output of one sample.
struct ProbeOut {
    tile: i32,
    verdict: u32,
    fitness: f32,
    _pad0: u32,
    beta: array<f32, 16>,
    px: array<f32, 16>,
    py: array<f32, 16>,
}


@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<uniform> job: Job;
@group(0) @binding(2) var<storage, read> active_tiles: array<u32>;
// n (center, half, lo, hi) per tile; read only with F6 on or from a box.
@group(0) @binding(3) var<storage, read> boxes: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> thresholds: array<f32>;
@group(0) @binding(5) var<storage, read> sources: array<u32>;
// [0]: candidates appended (may pass cap: then the host reruns smaller); from counts_base:
// (landed, feasible) per tile.
@group(0) @binding(6) var<storage, read_write> counts: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> candidates: array<Candidate>;
@group(0) @binding(8) var<storage, read_write> probe_out: array<ProbeOut>;
// Two halves. In the first, workgroup w of a dispatch owns [w * iters * WG_SIZE ..)
// [.. iters * WG_SIZE]: pass 1 writes its invocations' bit masks at the start (word m of
// invocation l at m * WG_SIZE + l), pass 2 reads them and then lists the marked samples over
// them. From job.survivors_at, workgroup w owns iters * WG_SIZE + 1 words: the number of its
// survivors of pass 2, then their samples, for pass 3.
@group(0) @binding(9) var<storage, read_write> landed: array<u32>;

var<workgroup> wg_counts: array<atomic<u32>, 2048>;

// ---- stream.rs ----------------------------------------------------------------------

const THREEFRY_PARITY: u32 = 0x1BD11BDAu;

// (high, low) words of the 64-bit product, from 16-bit halves: core WGSL has no mulhi.
fn mulhilo(a: u32, b: u32) -> vec2<u32> {
    let a_lo = a & 0xFFFFu;
    let a_hi = a >> 16u;
    let b_lo = b & 0xFFFFu;
    let b_hi = b >> 16u;
    let ll = a_lo * b_lo;
    let lh = a_lo * b_hi;
    let hl = a_hi * b_lo;
    let hh = a_hi * b_hi;
    let mid = (ll >> 16u) + (lh & 0xFFFFu) + (hl & 0xFFFFu);
    let hi = hh + (lh >> 16u) + (hl >> 16u) + (mid >> 16u);
    return vec2<u32>(hi, a * b);
}

fn rotl(x: u32, r: u32) -> u32 {
    return (x << r) | (x >> (32u - r));
}

// The Rust's rounds written out, its THREEFRY_ROT inlined (tests/shaders.rs checks them): a
// table indexed in a loop would live in memory on lavapipe.
fn threefry4x32_20(c: vec4<u32>, key: vec4<u32>) -> vec4<u32> {
    let k0 = key.x;
    let k1 = key.y;
    let k2 = key.z;
    let k3 = key.w;
    let k4 = THREEFRY_PARITY ^ k0 ^ k1 ^ k2 ^ k3;
    var x0 = c.x + k0;
    var x1 = c.y + k1;
    var x2 = c.z + k2;
    var x3 = c.w + k3;
    x0 += x1; x1 = rotl(x1, 10u) ^ x0; x2 += x3; x3 = rotl(x3, 26u) ^ x2;
    x0 += x3; x3 = rotl(x3, 11u) ^ x0; x2 += x1; x1 = rotl(x1, 21u) ^ x2;
    x0 += x1; x1 = rotl(x1, 13u) ^ x0; x2 += x3; x3 = rotl(x3, 27u) ^ x2;
    x0 += x3; x3 = rotl(x3, 23u) ^ x0; x2 += x1; x1 = rotl(x1, 5u) ^ x2;
    x0 += k1;
    x1 += k2;
    x2 += k3;
    x3 += k4 + 1u;
    x0 += x1; x1 = rotl(x1, 6u) ^ x0; x2 += x3; x3 = rotl(x3, 20u) ^ x2;
    x0 += x3; x3 = rotl(x3, 17u) ^ x0; x2 += x1; x1 = rotl(x1, 11u) ^ x2;
    x0 += x1; x1 = rotl(x1, 25u) ^ x0; x2 += x3; x3 = rotl(x3, 10u) ^ x2;
    x0 += x3; x3 = rotl(x3, 18u) ^ x0; x2 += x1; x1 = rotl(x1, 20u) ^ x2;
    x0 += k2;
    x1 += k3;
    x2 += k4;
    x3 += k0 + 2u;
    x0 += x1; x1 = rotl(x1, 10u) ^ x0; x2 += x3; x3 = rotl(x3, 26u) ^ x2;
    x0 += x3; x3 = rotl(x3, 11u) ^ x0; x2 += x1; x1 = rotl(x1, 21u) ^ x2;
    x0 += x1; x1 = rotl(x1, 13u) ^ x0; x2 += x3; x3 = rotl(x3, 27u) ^ x2;
    x0 += x3; x3 = rotl(x3, 23u) ^ x0; x2 += x1; x1 = rotl(x1, 5u) ^ x2;
    x0 += k3;
    x1 += k4;
    x2 += k0;
    x3 += k1 + 3u;
    x0 += x1; x1 = rotl(x1, 6u) ^ x0; x2 += x3; x3 = rotl(x3, 20u) ^ x2;
    x0 += x3; x3 = rotl(x3, 17u) ^ x0; x2 += x1; x1 = rotl(x1, 11u) ^ x2;
    x0 += x1; x1 = rotl(x1, 25u) ^ x0; x2 += x3; x3 = rotl(x3, 10u) ^ x2;
    x0 += x3; x3 = rotl(x3, 18u) ^ x0; x2 += x1; x1 = rotl(x1, 20u) ^ x2;
    x0 += k4;
    x1 += k0;
    x2 += k1;
    x3 += k2 + 4u;
    x0 += x1; x1 = rotl(x1, 10u) ^ x0; x2 += x3; x3 = rotl(x3, 26u) ^ x2;
    x0 += x3; x3 = rotl(x3, 11u) ^ x0; x2 += x1; x1 = rotl(x1, 21u) ^ x2;
    x0 += x1; x1 = rotl(x1, 13u) ^ x0; x2 += x3; x3 = rotl(x3, 27u) ^ x2;
    x0 += x3; x3 = rotl(x3, 23u) ^ x0; x2 += x1; x1 = rotl(x1, 5u) ^ x2;
    x0 += k0;
    x1 += k1;
    x2 += k2;
    x3 += k3 + 5u;
    return vec4<u32>(x0, x1, x2, x3);
}

fn stream_key(key: vec2<u32>) -> vec4<u32> {
    return vec4<u32>(key.x, key.y, 0u, 0u);
}

fn counter(index: vec2<u32>, stream: u32, block: u32) -> vec4<u32> {
    return vec4<u32>(index.x, index.y, stream, block);
}

fn angle_from_bits(bits: u32, center: f32, half: f32) -> f32 {
    let v = f32(i32(bits >> 8u) - 8388608) * (1.0 / 8388608.0);
    return fma(v, half, center);
}

// The random blocks of one sample, four angles' bits each (blocks past the arm's are not
// drawn).
struct Blocks {
    r0: vec4<u32>,
    r1: vec4<u32>,
    r2: vec4<u32>,
    r3: vec4<u32>,
}

fn draw_blocks(key: vec2<u32>, stream: u32, index: vec2<u32>) -> Blocks {
    let k = stream_key(key);
    var b: Blocks;
    b.r0 = threefry4x32_20(counter(index, stream, 0u), k);
    if N_LINKS > 4u {
        b.r1 = threefry4x32_20(counter(index, stream, 1u), k);
    }
    if N_LINKS > 8u {
        b.r2 = threefry4x32_20(counter(index, stream, 2u), k);
    }
    if N_LINKS > 12u {
        b.r3 = threefry4x32_20(counter(index, stream, 3u), k);
    }
    return b;
}

// The bits of angle i: lane i % 4 of block i / 4 (selects, as i is constant once unrolled).
fn bits_of(b: Blocks, i: u32) -> u32 {
    var r = b.r0;
    if i >= 4u {
        r = b.r1;
    }
    if i >= 8u {
        r = b.r2;
    }
    if i >= 12u {
        r = b.r3;
    }
    return r[i % 4u];
}

// The pose of the sample being finished (kernel.rs `Pose`): per-invocation state, so that
// no function copies it. p[0] is the base, p[i] the point after link i.
var<private> beta: array<f32, 16>;
var<private> p: array<vec2<f32>, 17>;

// Draws the angles of sample `index` into `beta`, each from its centre and half range.
fn draw_angles(key: vec2<u32>, stream: u32, index: vec2<u32>, source: i32) {
    let b = draw_blocks(key, stream, index);
    for (var i = 0u; i < N_LINKS; i++) {
        let box = source_box(source, i);
        beta[i] = angle_from_bits(bits_of(b, i), box.x, box.y);
    }
}

// ---- arm.rs -------------------------------------------------------------------------

const TWO_OVER_PI: f32 = 0.63661975;
const PIO2_HI: f32 = 1.5703125;
const PIO2_MID: f32 = 0.0004837513;
const PIO2_LO: f32 = 7.54979e-8;
const S1: f32 = -0.16666655;
const S2: f32 = 0.008332161;
const S3: f32 = -0.00019515296;
const C1: f32 = 0.041666646;
const C2: f32 = -0.0013887316;
const C3: f32 = 0.000024433157;

// (sin a, cos a). The Rust matches on the quadrant q = k & 3: (s, c), (c, -s), (-s, -c),
// (-c, s); here: swap on odd q, negate the sine for q = 2, 3 and the cosine for q = 1, 2.
fn sin_cos(a: f32) -> vec2<f32> {
    let k = floor(fma(a, TWO_OVER_PI, 0.5));
    var r = fma(-k, PIO2_HI, a);
    r = fma(-k, PIO2_MID, r);
    r = fma(-k, PIO2_LO, r);
    let z = r * r;
    let s = fma(fma(fma(S3, z, S2), z, S1), z * r, r);
    let c = fma(fma(fma(C3, z, C2), z, C1), z * z, fma(-0.5, z, 1.0));
    let q = i32(k) & 3;
    let odd = (q & 1) == 1;
    let sin = select(s, c, odd);
    let cos = select(c, s, odd);
    return vec2<f32>(select(sin, -sin, (q & 2) == 2), select(cos, -cos, ((q + 1) & 2) == 2));
}

fn link(i: u32) -> f32 {
    return params.links[i / 4u][i % 4u];
}

fn limit(i: u32) -> f32 {
    return params.limits[i / 4u][i % 4u];
}

// forward_f32 of arm.rs, called `fk` as in kernel.rs: `beta` to `p`.
fn fk() {
    p[0] = vec2<f32>(0.0, 0.0);
    var x = 0.0;
    var y = 0.0;
    var alpha = 0.0;
    for (var i = 0u; i < N_LINKS; i++) {
        alpha += beta[i];
        let sc = sin_cos(alpha);
        x = fma(link(i), sc.y, x);
        y = fma(link(i), sc.x, y);
        p[i + 1u] = vec2<f32>(x, y);
    }
}

// ---- kernel.rs: tile ----------------------------------------------------------------

fn tile_of(x: f32, y: f32) -> i32 {
    let c = floor((x - params.x_min) * params.inv_tile);
    let r = floor((y - params.y_min) * params.inv_tile);
    if (c >= 0.0) & (r >= 0.0) & (c < f32(params.cols)) & (r < f32(params.rows)) {
        return i32(r) * i32(params.cols) + i32(c);
    }
    return -1;
}

// p_i; p_0 is the base at the origin.
fn joint(i: u32) -> vec2<f32> {
    return p[i];
}

// ---- geometry.rs --------------------------------------------------------------------

fn orient(a: vec2<f32>, b: vec2<f32>, c: vec2<f32>) -> f32 {
    let t = (b.y - a.y) * (c.x - a.x);
    return fma(b.x - a.x, c.y - a.y, -t);
}

fn within_box(a: vec2<f32>, b: vec2<f32>, c: vec2<f32>) -> bool {
    return (c.x >= min(a.x, b.x)) & (c.x <= max(a.x, b.x)) & (c.y >= min(a.y, b.y))
        & (c.y <= max(a.y, b.y));
}

fn segments_intersect(a: vec2<f32>, b: vec2<f32>, c: vec2<f32>, d: vec2<f32>, eps: f32) -> bool {
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    let crossing = (((d1 > eps) & (d2 < -eps)) | ((d1 < -eps) & (d2 > eps)))
        & (((d3 > eps) & (d4 < -eps)) | ((d3 < -eps) & (d4 > eps)));
    return crossing | ((abs(d1) <= eps) & within_box(c, d, a))
        | ((abs(d2) <= eps) & within_box(c, d, b)) | ((abs(d3) <= eps) & within_box(a, b, c))
        | ((abs(d4) <= eps) & within_box(a, b, d));
}

// F3 against polygon k: point_in_convex_polygon(p_i) for i = 0..n and
// segment_meets_polygon(p_i, p_i+1) for i = 0..n-1 of the Rust, edge by edge for all joints
// at once (loops over joints innermost); kernel.rs has its scalar twin, tested against those
// predicates. Bit i of `out` is set when p_i lies strictly outside
// the edge's line: p_i is inside when no edge sets it, and link i is apart from the polygon
// when one edge sets bits i and i + 1 (the Rust's first separating test, the same
// orientations), or when every vertex lies strictly on one side of the link's line.
fn arm_meets_polygon(k: u32) -> bool {
    var outside = 0u;
    var apart = 0u;
    for (var e = 0u; e < POLY_EDGES; e++) {
        let edge = params.edges[k * POLY_EDGES + e];
        var out = 0u;
        for (var i = 0u; i <= N_LINKS; i++) {
            out |= select(0u, 1u << i, orient(edge.a, edge.b, p[i]) < 0.0);
        }
        outside |= out;
        apart |= out & (out >> 1u);
    }
    var hit = outside != (2u << N_LINKS) - 1u;
    for (var i = 0u; i < N_LINKS; i++) {
        var left = true;
        var right = true;
        for (var e = 0u; e < POLY_EDGES; e++) {
            let o = orient(p[i], p[i + 1u], params.edges[k * POLY_EDGES + e].a);
            left = left & (o > 0.0);
            right = right & (o < 0.0);
        }
        hit = hit | (((apart >> i) & 1u) == 0u) & !(left | right);
    }
    return hit;
}

fn distance2_to_segment(q: vec2<f32>, e: Edge) -> f32 {
    let px = q.x - e.a.x;
    let py = q.y - e.a.y;
    let dot = fma(px, e.d.x, py * e.d.y);
    let t = clamp(dot * e.inv_len2, 0.0, 1.0);
    let qx = fma(-t, e.d.x, px);
    let qy = fma(-t, e.d.y, py);
    return fma(qx, qx, qy * qy);
}

// ---- kernel.rs: feasibility, fitness ------------------------------------------------

// F1 for link i: does it cross a link j >= i + 2? Called with a constant i, so that the loop
// over j has a constant trip count.
fn crosses_later(i: u32) -> bool {
    let a = joint(i);
    let b = joint(i + 1u);
    var crossing = false;
    for (var j = i + 2u; j < N_LINKS; j++) {
        crossing = crossing | segments_intersect(a, b, joint(j), joint(j + 1u), 0.0);
    }
    return crossing;
}

fn feasibility(tile: i32) -> u32 {
    let v = feasibility_but_self_crossing(tile);
    if v != FEASIBLE {
        return v;
    }
    if self_crossing() {
        return SELF_CROSSING;
    }
    return FEASIBLE;
}

// Every test but F1: pass 2 runs these, pass 3 F1 and the fitness on the survivors.
fn feasibility_but_self_crossing(tile: i32) -> u32 {
    let n = N_LINKS;
    if tile < 0 {
        return AREA;
    }
    if active_tiles[tile] == 0u {
        return AREA;
    }
    if (params.flags & FLAG_F5) != 0u
        && ((abs(beta[n - 1u]) < params.f5_min_last) | (abs(beta[n - 2u]) > params.f5_max_prev)) {
        return READJUST;
    }
    if (params.flags & FLAG_F6) != 0u {
        let base = u32(tile) * n;
        var outside = false;
        for (var i = 0u; i < n; i++) {
            let b = boxes[base + i];
            outside = outside | (beta[i] < b.z) | (beta[i] > b.w);
        }
        if outside {
            return REFINE;
        }
    }
    let end = joint(n);
    if (params.flags & FLAG_F4) != 0u {
        var below = false;
        for (var k = 0u; k < N_POLYGONS; k++) {
            let above = params.above[k];
            below = below | ((end.x >= above.x) & (end.x <= above.y) & (end.y > above.z)
                & (joint(n - 1u).y <= end.y));
        }
        if below {
            return APPROACH;
        }
    }
    // F3: a joint inside, or a link meeting the polygon.
    var hit = false;
    for (var k = 0u; k < N_POLYGONS; k++) {
        hit = hit | arm_meets_polygon(k);
    }
    if hit {
        return OBSTACLE;
    }
    return FEASIBLE;
}

// F1: links i and j >= i + 2, one call per i (MAX_LINKS - 2 of them).
fn self_crossing() -> bool {
    let n = N_LINKS;
    var crossing = false;
    if n > 2u { crossing = crossing | crosses_later(0u); }
    if n > 3u { crossing = crossing | crosses_later(1u); }
    if n > 4u { crossing = crossing | crosses_later(2u); }
    if n > 5u { crossing = crossing | crosses_later(3u); }
    if n > 6u { crossing = crossing | crosses_later(4u); }
    if n > 7u { crossing = crossing | crosses_later(5u); }
    if n > 8u { crossing = crossing | crosses_later(6u); }
    if n > 9u { crossing = crossing | crosses_later(7u); }
    if n > 10u { crossing = crossing | crosses_later(8u); }
    if n > 11u { crossing = crossing | crosses_later(9u); }
    if n > 12u { crossing = crossing | crosses_later(10u); }
    if n > 13u { crossing = crossing | crosses_later(11u); }
    if n > 14u { crossing = crossing | crosses_later(12u); }
    if n > 15u { crossing = crossing | crosses_later(13u); }
    return crossing;
}

fn fitness() -> f32 {
    let n = N_LINKS;
    var sum = 0.0;
    var mn = 0.0;
    if N_POLYGONS > 0u {
        // As the Rust: the least squared distance of p_i to any edge, then its square root
        // (feasible poses only: F3 keeps every joint outside), summed and min'd over
        // i = 1..n in order. min() is exact, so taking it edge by edge for all joints at
        // once gives the same bits.
        var d2: array<f32, 17>;
        for (var i = 1u; i <= n; i++) {
            d2[i] = BIG;
        }
        for (var k = 0u; k < N_POLYGONS; k++) {
            for (var e = 0u; e < POLY_EDGES; e++) {
                let edge = params.edges[k * POLY_EDGES + e];
                for (var i = 1u; i <= n; i++) {
                    d2[i] = min(d2[i], distance2_to_segment(p[i], edge));
                }
            }
        }
        mn = BIG;
        for (var i = 1u; i <= n; i++) {
            let d = sqrt(d2[i]);
            sum += d;
            mn = min(mn, d);
        }
    }
    var bend = 0.0;
    for (var i = 0u; i < n; i++) {
        bend = fma(beta[i], beta[i], bend);
    }
    let f = params.w_sum * sum;
    let f2 = fma(params.w_min, mn, f);
    return fma(-params.w_bend, bend, f2);
}

// ---- one sample ---------------------------------------------------------------------

// The key index of sample v of this dispatch, and the tile whose box it draws from (-1: the
// joint limits).
struct Key {
    index: vec2<u32>,
    source: i32,
}

fn add64(a: vec2<u32>, b: u32) -> vec2<u32> {
    let lo = a.x + b;
    return vec2<u32>(lo, a.y + select(0u, 1u, lo < b));
}

fn sample_key(v: u32) -> Key {
    if !BOXES {
        return Key(add64(vec2<u32>(job.first_lo, job.first_hi), v), -1);
    }
    let w = job.offset + v;
    let tile = sources[job.source_first + w / job.per_tile];
    let j = w % job.per_tile;
    let m = mulhilo(tile, job.per_tile);
    return Key(add64(vec2<u32>(m.y, m.x), j), i32(tile));
}

// The centre and half range of angle i drawn from `source` (-1: the joint limits).
fn source_box(source: i32, i: u32) -> vec2<f32> {
    if !BOXES {
        return vec2<f32>(0.0, limit(i));
    }
    return boxes[u32(source) * N_LINKS + i].xy;
}

// draw_angles then fk: the pose of sample k into `beta` and `p`.
fn draw(k: Key) {
    draw_angles(vec2<u32>(params.seed_lo, params.seed_hi), job.stream, k.index, k.source);
    fk();
}

// The end point of sample v: draw_angles and fk fused, no pose kept, for the many samples
// that land nowhere useful. The same operations as draw, so the same bits.
fn end_point(v: u32) -> vec2<f32> {
    let k = sample_key(v);
    let b = draw_blocks(vec2<u32>(params.seed_lo, params.seed_hi), job.stream, k.index);
    var x = 0.0;
    var y = 0.0;
    var alpha = 0.0;
    for (var i = 0u; i < N_LINKS; i++) {
        var box = vec2<f32>(0.0, limit(i));
        if BOXES {
            box = boxes[u32(k.source) * N_LINKS + i].xy;
        }
        alpha += angle_from_bits(bits_of(b, i), box.x, box.y);
        let sc = sin_cos(alpha);
        x = fma(link(i), sc.y, x);
        y = fma(link(i), sc.x, y);
    }
    return vec2<f32>(x, y);
}

// Pass 1's bit for end point e of trip `it` of invocation g: set when the sample exists and
// its end point falls in an active tile (tile_of's arithmetic). The box of the active tiles
// first, so that `active_tiles` is read at a tile that exists.
fn mark(e: vec2<f32>, it: u32, g: u32, invocations: u32) -> u32 {
    let c = floor((e.x - params.x_min) * params.inv_tile);
    let r = floor((e.y - params.y_min) * params.inv_tile);
    let inside = (it * invocations + g < job.count) & (it < job.iters)
        & (c >= f32(job.col_lo)) & (c <= f32(job.col_hi)) & (r >= f32(job.row_lo))
        & (r <= f32(job.row_hi));
    let t = i32(r) * i32(params.cols) + i32(c);
    let on = active_tiles[select(0, t, inside)] != 0u;
    return select(0u, 1u << (it & 31u), inside & on);
}

// Pass 1, every sample: does its end point fall in an active tile? One bit per sample, in a
// word per 32 samples of an invocation. (Reading `active_tiles` here rather than in pass 2
// spares pass 2 the samples in the box's inactive tiles: +13 % on lavapipe.)
@compute @workgroup_size(WG_SIZE)
fn sample(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let invocations = nwg.x * WG_SIZE;
    let g = wid.x * WG_SIZE + lid;
    let base = wid.x * job.iters * WG_SIZE;
    // Past the count, the last sample again (its bit is not set).
    let last = job.count - 1u;
    var word = 0u;
    // Four samples a trip, written out (a loop this long is not unrolled): their long chains
    // of dependent operations (the stream's rounds, the running angle) interleave, which one
    // sample at a time left idle (+20 % on lavapipe).
    for (var it = 0u; it < job.iters; it += 4u) {
        let e0 = end_point(min(it * invocations + g, last));
        let e1 = end_point(min((it + 1u) * invocations + g, last));
        let e2 = end_point(min((it + 2u) * invocations + g, last));
        let e3 = end_point(min((it + 3u) * invocations + g, last));
        word |= mark(e0, it, g, invocations) | mark(e1, it + 1u, g, invocations)
            | mark(e2, it + 2u, g, invocations) | mark(e3, it + 3u, g, invocations);
        if (((it + 4u) & 31u) == 0u) | (it + 4u >= job.iters) {
            landed[base + (it >> 5u) * WG_SIZE + lid] = word;
            word = 0u;
        }
    }
}

// Pass 2's landed count for a tile: in shared memory where the grid fits, flushed once per
// workgroup (a tenth of all samples land).
fn count_landed(local: bool, tile: u32) {
    if local {
        atomicAdd(&wg_counts[tile], 1u);
    } else {
        atomicAdd(&counts[job.counts_base + 2u * tile], 1u);
    }
}

// Pass 3's feasible count: straight into storage, the feasible being too few to repay a
// workgroup's clearing and flushing of every tile's counter.
fn count_feasible(tile: u32) {
    atomicAdd(&counts[job.counts_base + 2u * tile + 1u], 1u);
}

// Where workgroup w's survivors of pass 2 go in `landed`: their number, then their samples.
fn survivors_region(w: u32) -> u32 {
    return job.survivors_at + w * (job.iters * WG_SIZE + 1u);
}

var<workgroup> wg_survivors: atomic<u32>;

// Pass 2 for a sample that landed: the landed count, then every test but F1. The survivors
// (a quarter of those landing in the obstacle scenario) are listed for pass 3, so that F1
// and the fitness run on full lanes.
fn screen(v: u32, local: bool, region: u32) {
    let k = sample_key(v);
    draw(k);
    let tile = tile_of(p[N_LINKS].x, p[N_LINKS].y);
    if tile < 0 {
        return;
    }
    let t = u32(tile);
    if active_tiles[t] == 0u {
        return;
    }
    count_landed(local, t);
    if feasibility_but_self_crossing(tile) != FEASIBLE {
        return;
    }
    let s = atomicAdd(&wg_survivors, 1u);
    landed[region + 1u + s] = v;
}

// Pass 3 for a survivor of pass 2: F1, the feasible count, fitness, threshold, append.
fn finish(v: u32) {
    let k = sample_key(v);
    draw(k);
    let t = u32(tile_of(p[N_LINKS].x, p[N_LINKS].y));
    if self_crossing() {
        return;
    }
    count_feasible(t);
    let f = fitness();
    if f >= thresholds[t] {
        let slot = atomicAdd(&counts[0], 1u);
        if slot < job.cap {
            candidates[slot] = Candidate(t | (job.tag << 24u), f, k.index.x, k.index.y);
        }
    }
}

// Pass 2, dispatched as pass 1 was: workgroup w lists the samples its invocations marked
// (each invocation its own, at its place in a prefix sum of the counts), screens them and
// lists the survivors, counting the landed per tile in workgroup memory first.
var<workgroup> wg_prefix: array<u32, WG_SIZE>;
var<workgroup> wg_total: u32;

@compute @workgroup_size(WG_SIZE)
fn finish_landed(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let local = params.cols * params.rows <= WG_TILES;
    if local {
        for (var t = lid; t < params.cols * params.rows; t += WG_SIZE) {
            atomicStore(&wg_counts[t], 0u);
        }
    }
    if lid == 0u {
        atomicStore(&wg_survivors, 0u);
    }
    let invocations = nwg.x * WG_SIZE;
    let g = wid.x * WG_SIZE + lid;
    let base = wid.x * job.iters * WG_SIZE;
    let words = (job.iters + 31u) / 32u;
    var masks: array<u32, MAX_MASK_WORDS>;
    var marked = 0u;
    for (var m = 0u; m < MAX_MASK_WORDS; m++) {
        if m < words {
            masks[m] = landed[base + m * WG_SIZE + lid];
            marked += countOneBits(masks[m]);
        }
    }
    wg_prefix[lid] = marked;
    // Every mask is read before the list overwrites them.
    storageBarrier();
    workgroupBarrier();
    if lid == 0u {
        var sum = 0u;
        for (var l = 0u; l < WG_SIZE; l++) {
            let c = wg_prefix[l];
            wg_prefix[l] = sum;
            sum += c;
        }
        wg_total = sum;
    }
    workgroupBarrier();
    var at = base + wg_prefix[lid];
    for (var m = 0u; m < MAX_MASK_WORDS; m++) {
        var bits = select(0u, masks[m], m < words);
        while bits != 0u {
            let it = m * 32u + countTrailingZeros(bits);
            bits &= bits - 1u;
            landed[at] = it * invocations + g;
            at += 1u;
        }
    }
    storageBarrier();
    let n = workgroupUniformLoad(&wg_total);
    let region = survivors_region(wid.x);
    for (var i = lid; i < n; i += WG_SIZE) {
        screen(landed[base + i], local, region);
    }
    workgroupBarrier();
    if lid == 0u {
        landed[region] = atomicLoad(&wg_survivors);
    }
    if local {
        for (var t = lid; t < params.cols * params.rows; t += WG_SIZE) {
            let c = atomicLoad(&wg_counts[t]);
            if c != 0u {
                atomicAdd(&counts[job.counts_base + 2u * t], c);
            }
        }
    }
}

// Pass 3, dispatched as pass 2 was: workgroup w finishes its survivors of pass 2.
@compute @workgroup_size(WG_SIZE)
fn finish_survivors(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let region = survivors_region(wid.x);
    let n = landed[region];
    for (var i = lid; i < n; i += WG_SIZE) {
        finish(landed[region + 1u + i]);
    }
}

// Twin of kernel.rs `evaluate`: every output of sample v, feasible or not.
@compute @workgroup_size(WG_SIZE)
fn probe(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let invocations = nwg.x * WG_SIZE;
    for (var it = 0u; it < job.iters; it++) {
        let v = it * invocations + gid.x;
        if v < job.count {
            draw(sample_key(v));
            let tile = tile_of(p[N_LINKS].x, p[N_LINKS].y);
            let verdict = feasibility(tile);
            var f = 0.0;
            if verdict == FEASIBLE {
                f = fitness();
            }
            var out: ProbeOut;
            out.tile = tile;
            out.verdict = verdict;
            out.fitness = f;
            out.beta = beta;
            for (var i = 0u; i < N_LINKS; i++) {
                out.px[i] = p[i + 1u].x;
                out.py[i] = p[i + 1u].y;
            }
            probe_out[v] = out;
        }
    }
}
