// The entry points and what they share with the host: twin of src/sampling/passes.rs
// (sample_key, end_point, mark) and of the buffers of src/sampling/gpu/ (Job, Candidate,
// ProbeOut, the bindings).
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
//
// WG_SIZE and MAX_MASK_WORDS come from the generated header (src/sampling/gpu/layout.rs
// sizes the buffers with the same numbers).

// Angles from the boxes of `sources` (refinement) rather than the joint limits: a pipeline
// constant like N_LINKS, so neither kind of dispatch pays for the other's branch.
override BOXES: bool = false;

// Tiles whose landed counts a workgroup accumulates in shared memory before one flush; larger
// grids count straight into the storage buffer.
const WG_TILES: u32 = 2048u;

// Twin of gpu/layout.rs `Job`: one dispatch's share of a batch (uniform binding 1, dynamic offset).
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

// Twin of gpu/layout.rs `GpuCandidate`: what comes back of a sample that may enter a pool.
struct Candidate {
    // The tile in the low 24 bits, the dispatch's tag above.
    tile: u32,
    fitness: f32,
    index_lo: u32,
    index_hi: u32,
}

// Twin of gpu/probe.rs `ProbeOut`: every output of one sample.
struct ProbeOut {
    tile: i32,
    verdict: u32,
    fitness: f32,
    _pad0: u32,
    beta: array<f32, MAX_LINKS>,
    px: array<f32, MAX_LINKS>,
    py: array<f32, MAX_LINKS>,
}

// The bind group of gpu/buffers.rs, one layout for every entry point.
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

var<workgroup> wg_counts: array<atomic<u32>, WG_TILES>;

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
