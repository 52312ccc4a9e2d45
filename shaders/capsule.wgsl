// Distances of segments, points and boxes in 3-D: twin of src/geometry/capsule.rs, function
// for function (dot3, along, seg_seg_dist2, point_seg_dist2, point_box_dist2,
// segment_meets_box, capsule_meets_box), the same f32 operations in the same order. Every
// multiply-add is a plain multiply, then a plain add, as the Rust's `madd`: lavapipe
// rounds WGSL's fma() so, and then both executors agree bit for bit.

fn dot3(a: vec3<f32>, b: vec3<f32>) -> f32 {
    return a.x * b.x + (a.y * b.y + a.z * b.z);
}

fn along(p: vec3<f32>, d: vec3<f32>, s: f32) -> vec3<f32> {
    return d * s + p;
}

fn clamp01(v: f32) -> f32 {
    return min(max(v, 0.0), 1.0);
}

fn seg_seg_dist2(p1: vec3<f32>, q1: vec3<f32>, p2: vec3<f32>, q2: vec3<f32>) -> f32 {
    let d1 = q1 - p1;
    let d2 = q2 - p2;
    let r = p1 - p2;
    let a = dot3(d1, d1);
    let e = dot3(d2, d2);
    let f = dot3(d2, r);
    var s = 0.0;
    var t = 0.0;
    if a <= 0.0 && e <= 0.0 {
        return dot3(r, r);
    }
    if a <= 0.0 {
        t = clamp01(f / e);
    } else {
        let c = dot3(d1, r);
        if e <= 0.0 {
            s = clamp01(-c / a);
        } else {
            let b = dot3(d1, d2);
            let denom = a * e + -(b * b);
            if denom > 0.0 {
                s = clamp01((b * f + -(c * e)) / denom);
            }
            t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = clamp01(-c / a);
            } else if t > 1.0 {
                t = 1.0;
                s = clamp01((b - c) / a);
            }
        }
    }
    let g = along(p1, d1, s) - along(p2, d2, t);
    return dot3(g, g);
}

fn point_seg_dist2(p: vec3<f32>, a: vec3<f32>, b: vec3<f32>) -> f32 {
    let d = b - a;
    let w = p - a;
    let dd = dot3(d, d);
    var t = 0.0;
    if dd > 0.0 {
        t = clamp01(dot3(w, d) / dd);
    }
    let g = p - along(a, d, t);
    return dot3(g, g);
}

fn point_box_dist2(p: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> f32 {
    let g = p - min(max(p, lo), hi);
    return dot3(g, g);
}

fn segment_meets_box(a: vec3<f32>, b: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> bool {
    let e = (hi - lo) * 0.5;
    let d = (b - a) * 0.5;
    let m = (((a + b) - lo) - hi) * 0.5;
    let ad = abs(d);
    if any(abs(m) > e + ad) {
        return false;
    }
    // The pairs (i, j) = (1, 2), (2, 0), (0, 1) of the Rust's loop.
    if abs(m.y * d.z + -(m.z * d.y)) > e.y * ad.z + e.z * ad.y {
        return false;
    }
    if abs(m.z * d.x + -(m.x * d.z)) > e.z * ad.x + e.x * ad.z {
        return false;
    }
    if abs(m.x * d.y + -(m.y * d.x)) > e.x * ad.y + e.y * ad.x {
        return false;
    }
    return true;
}

// Edge c of the four along axis k: from the corner with the other two axes at lo or hi
// by the bits of c (axis (k + 1) % 3 by bit 0, (k + 2) % 3 by bit 1), to hi along k.
fn box_edge_start(k: u32, c: u32, lo: vec3<f32>, hi: vec3<f32>) -> vec3<f32> {
    var p = lo;
    let i = (k + 1u) % 3u;
    let j = (k + 2u) % 3u;
    p[i] = select(lo[i], hi[i], (c & 1u) != 0u);
    p[j] = select(lo[j], hi[j], (c & 2u) != 0u);
    return p;
}

fn capsule_meets_box(a: vec3<f32>, b: vec3<f32>, r: f32, lo: vec3<f32>, hi: vec3<f32>) -> bool {
    if any(max(a, b) < lo - r) || any(min(a, b) > hi + r) {
        return false;
    }
    if segment_meets_box(a, b, lo, hi) {
        return true;
    }
    let r2 = r * r;
    if point_box_dist2(a, lo, hi) < r2 || point_box_dist2(b, lo, hi) < r2 {
        return true;
    }
    for (var k = 0u; k < 3u; k++) {
        for (var c = 0u; c < 4u; c++) {
            let p = box_edge_start(k, c, lo, hi);
            var q = p;
            q[k] = hi[k];
            if seg_seg_dist2(a, b, p, q) < r2 {
                return true;
            }
        }
    }
    return false;
}
