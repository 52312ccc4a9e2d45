// Segment and polygon predicates: twin of src/geometry.rs (orient, within_box,
// segments_intersect, distance2_to_segment). The Rust's point_in_convex_polygon and
// segment_meets_polygon are fused for the whole arm in kernel.wgsl's arm_meets_polygon.

// Twin of geometry.rs `Edge` (32 bytes).
struct Edge {
    a: vec2<f32>,
    b: vec2<f32>,
    d: vec2<f32>,
    inv_len2: f32,
    _pad: f32,
}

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

fn distance2_to_segment(q: vec2<f32>, e: Edge) -> f32 {
    let px = q.x - e.a.x;
    let py = q.y - e.a.y;
    let dot = fma(px, e.d.x, py * e.d.y);
    let t = clamp(dot * e.inv_len2, 0.0, 1.0);
    let qx = fma(-t, e.d.x, px);
    let qy = fma(-t, e.d.y, py);
    return fma(qx, qx, qy * qy);
}
