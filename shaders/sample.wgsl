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
// - Two passes. `sample` draws every sample and keeps the few that land in an active tile;
//   `finish_landed` runs the long tests on those only, every lane busy. (lavapipe runs the
//   code of a branch even when no lane takes it.)
// - The pose lives in private variables, not passed by value (which copies it per call).
// - Loops over joints are innermost, with the constant trip count N_LINKS, so the compiler
//   unrolls them and keeps the joints in registers; loops over polygon edges go outside.
// - Predicates combine with the non-short-circuit `&`, `|` (the Rust's `&&`, `||` give the
//   same results); each feasibility stage tests all its cases before its one early return;
//   sin_cos picks its quadrant with select().
//
// Entry points: `sample` and `finish_landed` (production: counts per tile and
// an atomic append of the candidates that can still enter a pool), `probe` (every output of
// every sample, for the parity tests).

const MAX_LINKS: u32 = 16u;
const MAX_POLYGONS: u32 = 16u;
const MAX_VERTICES: u32 = 64u;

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
// Angles from the boxes of `sources` (refinement) rather than the joint limits: a pipeline
// constant too, so neither kind of dispatch pays for the other's branch.
override BOXES: bool = false;

// Tiles whose counts a workgroup accumulates in shared memory before one flush; larger grids
// count straight into the storage buffer.
const WG_TILES: u32 = 1024u;
const WG_SIZE: u32 = 64u;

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
    _pad0: u32,
    links: array<vec4<f32>, 4>,
    limits: array<vec4<f32>, 4>,
    polygons: array<vec4<u32>, 16>,
    above: array<vec4<f32>, 16>,
    edges: array<Edge, 64>,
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
    // Where in `landed` each workgroup's count of listed samples goes.
    landed_counts: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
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
// Pass 1's list of samples for pass 2: workgroup w of a dispatch lists its samples at
// [w * iters * WG_SIZE ..) and their number at [landed_counts + w], so that no two
// workgroups append to one counter.
@group(0) @binding(9) var<storage, read_write> landed: array<u32>;

var<workgroup> wg_counts: array<atomic<u32>, 2048>;

// ---- stream.rs ----------------------------------------------------------------------

const PHILOX_M0: u32 = 0xD2511F53u;
const PHILOX_M1: u32 = 0xCD9E8D57u;
const PHILOX_W0: u32 = 0x9E3779B9u;
const PHILOX_W1: u32 = 0xBB67AE85u;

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

fn philox4x32_10(c: vec4<u32>, key: vec2<u32>) -> vec4<u32> {
    var ctr = c;
    var k0 = key.x;
    var k1 = key.y;
    for (var round = 0u; round < 10u; round++) {
        let p0 = mulhilo(PHILOX_M0, ctr.x);
        let p1 = mulhilo(PHILOX_M1, ctr.z);
        ctr = vec4<u32>(p1.x ^ ctr.y ^ k0, p1.y, p0.x ^ ctr.w ^ k1, p0.y);
        // The Rust bumps the key before rounds 1..9; bumping after each round is the same.
        k0 = k0 + PHILOX_W0;
        k1 = k1 + PHILOX_W1;
    }
    return ctr;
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
    var b: Blocks;
    b.r0 = philox4x32_10(counter(index, stream, 0u), key);
    if N_LINKS > 4u {
        b.r1 = philox4x32_10(counter(index, stream, 1u), key);
    }
    if N_LINKS > 8u {
        b.r2 = philox4x32_10(counter(index, stream, 2u), key);
    }
    if N_LINKS > 12u {
        b.r3 = philox4x32_10(counter(index, stream, 3u), key);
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

// The polygon tests, edge by edge for all joints at once (loops over joints innermost):
// bit i of the result is set when p_i lies outside polygon k, i.e. when the Rust's
// point_in_convex_polygon(p_i) is false.
fn outside_convex_polygon(k: u32) -> u32 {
    let first = params.polygons[k].x;
    let end = first + params.polygons[k].y;
    var outside = 0u;
    for (var e = first; e < end; e++) {
        let edge = params.edges[e];
        for (var i = 0u; i <= N_LINKS; i++) {
            outside |= select(0u, 1u << i, orient(edge.a, edge.b, p[i]) < 0.0);
        }
    }
    return outside;
}

fn distance_to_segment(q: vec2<f32>, e: Edge) -> f32 {
    let px = q.x - e.a.x;
    let py = q.y - e.a.y;
    let dot = fma(px, e.d.x, py * e.d.y);
    let t = clamp(dot * e.inv_len2, 0.0, 1.0);
    let qx = fma(-t, e.d.x, px);
    let qy = fma(-t, e.d.y, py);
    return sqrt(fma(qx, qx, qy * qy));
}

// ---- kernel.rs: feasibility, fitness ------------------------------------------------

fn feasibility(tile: i32) -> u32 {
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
        for (var k = 0u; k < params.n_polygons; k++) {
            let above = params.above[k];
            below = below | ((end.x >= above.x) & (end.x <= above.y) & (end.y > above.z)
                & (joint(n - 1u).y <= end.y));
        }
        if below {
            return APPROACH;
        }
    }
    // F3: a joint inside, or a link through an edge.
    var hit = false;
    let all = (2u << n) - 1u;
    for (var k = 0u; k < params.n_polygons; k++) {
        hit = hit | (outside_convex_polygon(k) != all);
        let first = params.polygons[k].x;
        let last = first + params.polygons[k].y;
        for (var e = first; e < last; e++) {
            let edge = params.edges[e];
            for (var i = 0u; i < n; i++) {
                hit = hit | segments_intersect(joint(i), joint(i + 1u), edge.a, edge.b, 0.0);
            }
        }
    }
    if hit {
        return OBSTACLE;
    }
    // F1: links i and j >= i + 2.
    var crossing = false;
    for (var i = 0u; i + 2u < n; i++) {
        let a = joint(i);
        let b = joint(i + 1u);
        for (var j = 2u; j < n; j++) {
            crossing = crossing
                | ((j >= i + 2u) & segments_intersect(a, b, joint(j), joint(j + 1u), 0.0));
        }
    }
    if crossing {
        return SELF_CROSSING;
    }
    return FEASIBLE;
}

fn fitness() -> f32 {
    let n = N_LINKS;
    var sum = 0.0;
    var mn = 0.0;
    if params.n_polygons > 0u {
        // The Rust: d_i = min over polygons of distance_to_polygon(p_i) (0 inside, else the
        // least distance to an edge), then sum and min over i = 1..n in order. min() is
        // exact, so taking it edge by edge for all joints at once gives the same bits.
        var d: array<f32, 17>;
        for (var i = 1u; i <= n; i++) {
            d[i] = BIG;
        }
        for (var k = 0u; k < params.n_polygons; k++) {
            let outside = outside_convex_polygon(k);
            var dk: array<f32, 17>;
            for (var i = 1u; i <= n; i++) {
                dk[i] = BIG;
            }
            let first = params.polygons[k].x;
            let last = first + params.polygons[k].y;
            for (var e = first; e < last; e++) {
                let edge = params.edges[e];
                for (var i = 1u; i <= n; i++) {
                    dk[i] = min(dk[i], distance_to_segment(p[i], edge));
                }
            }
            for (var i = 1u; i <= n; i++) {
                d[i] = min(d[i], select(0.0, dk[i], (outside & (1u << i)) != 0u));
            }
        }
        mn = BIG;
        for (var i = 1u; i <= n; i++) {
            sum += d[i];
            mn = min(mn, d[i]);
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

// Pass 1, every sample: does it land in an active tile? tile_of's arithmetic, tested first
// against the box of rows and columns holding every active tile, so that only the few
// inside read `active_tiles`. Those that land are listed for pass 2.
var<workgroup> listed: atomic<u32>;

@compute @workgroup_size(WG_SIZE)
fn sample(
    @builtin(global_invocation_id) gid: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    if lid == 0u {
        atomicStore(&listed, 0u);
    }
    workgroupBarrier();
    let invocations = nwg.x * WG_SIZE;
    let base = wid.x * job.iters * WG_SIZE;
    let lo = vec2<f32>(f32(job.col_lo), f32(job.row_lo));
    let hi = vec2<f32>(f32(job.col_hi), f32(job.row_hi));
    for (var it = 0u; it < job.iters; it++) {
        let v = it * invocations + gid.x;
        if v < job.count {
            let e = end_point(v);
            let c = floor((e.x - params.x_min) * params.inv_tile);
            let r = floor((e.y - params.y_min) * params.inv_tile);
            if (c >= lo.x) & (c <= hi.x) & (r >= lo.y) & (r <= hi.y) {
                if active_tiles[i32(r) * i32(params.cols) + i32(c)] != 0u {
                    landed[base + atomicAdd(&listed, 1u)] = v;
                }
            }
        }
    }
    workgroupBarrier();
    if lid == 0u {
        landed[job.landed_counts + wid.x] = atomicLoad(&listed);
    }
}

fn count(local: bool, tile: u32, which: u32) {
    if local {
        atomicAdd(&wg_counts[2u * tile + which], 1u);
    } else {
        atomicAdd(&counts[job.counts_base + 2u * tile + which], 1u);
    }
}

// The rest for a sample that landed: counts, feasibility, fitness, threshold, append.
fn finish(v: u32, local: bool) {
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
    count(local, t, 0u);
    if feasibility(tile) != FEASIBLE {
        return;
    }
    count(local, t, 1u);
    let f = fitness();
    if f >= thresholds[t] {
        let slot = atomicAdd(&counts[0], 1u);
        if slot < job.cap {
            candidates[slot] = Candidate(t | (job.tag << 24u), f, k.index.x, k.index.y);
        }
    }
}

// Pass 2, dispatched as pass 1 was: workgroup w finishes what workgroup w listed, counting
// per tile in workgroup memory first.
@compute @workgroup_size(WG_SIZE)
fn finish_landed(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
) {
    let tiles = params.cols * params.rows;
    let local = tiles <= WG_TILES;
    if local {
        for (var t = lid; t < 2u * tiles; t += WG_SIZE) {
            atomicStore(&wg_counts[t], 0u);
        }
    }
    workgroupBarrier();
    let base = wid.x * job.iters * WG_SIZE;
    let n = landed[job.landed_counts + wid.x];
    for (var i = lid; i < n; i += WG_SIZE) {
        finish(landed[base + i], local);
    }
    workgroupBarrier();
    if local {
        for (var t = lid; t < 2u * tiles; t += WG_SIZE) {
            let c = atomicLoad(&wg_counts[t]);
            if c != 0u {
                atomicAdd(&counts[job.counts_base + t], c);
            }
        }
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
