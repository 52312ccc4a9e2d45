// One sample, start to end: twin of src/sampling/kernel.rs (Params, tile_of,
// arm_meets_polygon, feasibility, fitness): the same functions under the same names, the
// same f32 operations in the same order. Every multiply-add is an explicit fma(): a bare
// a * b + c may be contracted by a GPU compiler, which the Rust never does. (WGSL does not
// promise that fma() is fused: lavapipe of Mesa 22 rounds the product and the sum apart,
// so its poses differ from the CPU's in the last bits.) No round(): WGSL's is ties-to-even,
// the Rust floors fma(a, 2/pi, 0.5).
//
// MAX_LINKS, MAX_POLYGONS, MAX_EDGES, the FLAG_* bits and the verdict codes come from the
// header that src/sampling/gpu/pipelines.rs generates from the Rust constants. The
// functions read the bindings `params`, `active_tiles` and `boxes` of passes.wgsl.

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
    links: array<vec4<f32>, MAX_LINKS / 4u>,
    limits: array<vec4<f32>, MAX_LINKS / 4u>,
    above: array<vec4<f32>, MAX_POLYGONS>,
    edges: array<Edge, MAX_EDGES>,
}

// The pose of the sample being finished (kernel.rs `Pose`): per-invocation state, so that
// no function copies it. p[0] is the base, p[i] the point after link i.
var<private> beta: array<f32, MAX_LINKS>;
var<private> p: array<vec2<f32>, MAX_LINKS + 1u>;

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

// F3 against polygon k: point_in_convex_polygon(p_i) for i = 0..n and
// segment_meets_polygon(p_i, p_i+1) for i = 0..n-1 of geometry.rs, edge by edge for all
// joints at once (loops over joints innermost); kernel.rs has its scalar twin, tested
// against those predicates. Bit i of `out` is set when p_i lies strictly outside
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

// F1: links i and j >= i + 2, one call per i (MAX_LINKS - 2 of them, written out: a loop
// over i would not unroll).
const_assert MAX_LINKS <= 16u;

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
        var d2: array<f32, MAX_LINKS + 1u>;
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
