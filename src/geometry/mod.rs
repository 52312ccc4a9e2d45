//! Segment and polygon predicates in f32, the sampler's (twins of the functions of the same
//! names in `shaders/geometry.wgsl`; the shader fuses [`point_in_convex_polygon`] and
//! [`segment_meets_polygon`] for a whole arm in `arm_meets_polygon`, whose Rust twin is in
//! `sampling/kernel.rs`). Every multiply-add is an explicit fma so a GPU compiler cannot
//! contract it differently; the property tests in `tests/geometry.rs` hold them to an exact
//! reference. And [`AboveBox`], F4's region, for the sampler and the checker alike. The
//! spatial arm's capsules are [`capsule`]'s.

pub mod capsule;

pub type P2 = [f32; 2];

/// Twice the signed area of (a, b, c): positive when c lies left of a->b.
#[inline(always)]
pub fn orient(a: P2, b: P2, c: P2) -> f32 {
    let t = (b[1] - a[1]) * (c[0] - a[0]);
    (b[0] - a[0]).mul_add(c[1] - a[1], -t)
}

/// c lies within the bounding box of segment ab (used once c is known collinear).
#[inline(always)]
fn within_box(a: P2, b: P2, c: P2) -> bool {
    c[0] >= a[0].min(b[0])
        && c[0] <= a[0].max(b[0])
        && c[1] >= a[1].min(b[1])
        && c[1] <= a[1].max(b[1])
}

/// Closed segments ab and cd share a point (crossing, touching, shared end or collinear
/// overlap). Orientations within `eps` of zero (twice a triangle's area) count as
/// collinear; such a point must still lie in the other segment's bounding box. The sampler
/// uses eps = 0: exact on f32 inputs.
#[inline(always)]
pub fn segments_intersect(a: P2, b: P2, c: P2, d: P2, eps: f32) -> bool {
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    {
        return true;
    }
    (d1.abs() <= eps && within_box(c, d, a))
        || (d2.abs() <= eps && within_box(c, d, b))
        || (d3.abs() <= eps && within_box(a, b, c))
        || (d4.abs() <= eps && within_box(a, b, d))
}

/// One edge of a counter-clockwise convex polygon, with what the predicates need
/// precomputed on the host. Twin of `Edge` in `shaders/geometry.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Edge {
    pub a: P2,
    pub b: P2,
    /// b - a
    pub d: P2,
    /// 1 / |b - a|^2
    pub inv_len2: f32,
    pub _pad: f32,
}

impl Edge {
    pub fn new(a: [f64; 2], b: [f64; 2]) -> Self {
        let (a32, b32) = ([a[0] as f32, a[1] as f32], [b[0] as f32, b[1] as f32]);
        let d = [b32[0] - a32[0], b32[1] - a32[1]];
        let len2 = (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2);
        Self {
            a: a32,
            b: b32,
            d,
            inv_len2: (1.0 / len2) as f32,
            _pad: 0.0,
        }
    }

    /// The edges of counter-clockwise vertices.
    pub fn polygon(v: &[[f64; 2]]) -> Vec<Self> {
        (0..v.len())
            .map(|i| Self::new(v[i], v[(i + 1) % v.len()]))
            .collect()
    }
}

/// p inside or on a counter-clockwise convex polygon.
#[inline(always)]
pub fn point_in_convex_polygon(p: P2, edges: &[Edge]) -> bool {
    edges.iter().all(|e| orient(e.a, e.b, p) >= 0.0)
}

/// Closed segment ab meets the counter-clockwise convex polygon (the shader tests it for
/// every link at once in `arm_meets_polygon`). By separating axes: they are apart exactly when both ends lie
/// strictly outside one edge's line, or every vertex strictly on one side of ab's line.
/// Touching counts as meeting. Far cheaper than testing ab against every edge, and the
/// orientations of the first test are those of [`point_in_convex_polygon`] on the ends.
#[inline(always)]
pub fn segment_meets_polygon(a: P2, b: P2, edges: &[Edge]) -> bool {
    if edges
        .iter()
        .any(|e| orient(e.a, e.b, a) < 0.0 && orient(e.a, e.b, b) < 0.0)
    {
        return false;
    }
    let (mut left, mut right) = (true, true);
    for e in edges {
        let o = orient(a, b, e.a);
        left &= o > 0.0;
        right &= o < 0.0;
    }
    !(left || right)
}

/// Squared distance from p to segment e (twin of `distance2_to_segment`).
#[inline(always)]
pub fn distance2_to_segment(p: P2, e: &Edge) -> f32 {
    let (px, py) = (p[0] - e.a[0], p[1] - e.a[1]);
    let dot = px.mul_add(e.d[0], py * e.d[1]);
    let t = (dot * e.inv_len2).clamp(0.0, 1.0);
    let qx = (-t).mul_add(e.d[0], px);
    let qy = (-t).mul_add(e.d[1], py);
    qx.mul_add(qx, qy * qy)
}

/// Distance from p to segment e.
#[inline(always)]
pub fn distance_to_segment(p: P2, e: &Edge) -> f32 {
    distance2_to_segment(p, e).sqrt()
}

/// Distance from p to a convex polygon, 0 inside.
#[inline(always)]
pub fn distance_to_polygon(p: P2, edges: &[Edge]) -> f32 {
    if point_in_convex_polygon(p, edges) {
        return 0.0;
    }
    edges
        .iter()
        .fold(f32::INFINITY, |m, e| m.min(distance_to_segment(p, e)))
}

/// F4's region over an obstacle: an end point with x in [x_lo, x_hi] higher than the
/// obstacle's top must be approached from above (the last joint higher than the end point).
/// One definition for the sampler (`Params::above`, rounded to f32) and for the checker of
/// given poses (`check.rs`, in f64), so that both mean the same region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AboveBox {
    pub x_lo: f64,
    pub x_hi: f64,
    pub top: f64,
}

impl AboveBox {
    /// The region over a polygon given by its vertices.
    pub fn of(polygon: &[[f64; 2]]) -> Self {
        let xs = polygon.iter().map(|v| v[0]);
        Self {
            x_lo: xs.clone().fold(f64::INFINITY, f64::min),
            x_hi: xs.fold(f64::NEG_INFINITY, f64::max),
            top: polygon
                .iter()
                .map(|v| v[1])
                .fold(f64::NEG_INFINITY, f64::max),
        }
    }
}

/// Signed distance from `q` to a convex counter-clockwise polygon and its gradient (unit).
pub fn signed_distance(poly: &[[f64; 2]], q: [f64; 2]) -> (f64, [f64; 2]) {
    let n = poly.len();
    let (mut best_in, mut normal_in) = (f64::NEG_INFINITY, [0.0, 0.0]);
    let (mut best_out, mut dir_out) = (f64::INFINITY, [0.0, 0.0]);
    let mut inside = true;
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = ex.hypot(ey);
        let normal = [ey / len, -ex / len];
        let o = normal[0] * (q[0] - a[0]) + normal[1] * (q[1] - a[1]);
        if o > 0.0 {
            inside = false;
        }
        if o > best_in {
            (best_in, normal_in) = (o, normal);
        }
        let t = (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / (len * len)).clamp(0.0, 1.0);
        let (dx, dy) = (q[0] - a[0] - t * ex, q[1] - a[1] - t * ey);
        let d = dx.hypot(dy);
        if d < best_out {
            best_out = d;
            dir_out = if d > 0.0 { [dx / d, dy / d] } else { normal };
        }
    }
    if inside {
        (best_in, normal_in)
    } else {
        (best_out, dir_out)
    }
}

/// Signed clearance of link ab from a convex polygon, the link's point that attains it and
/// the unit direction in which moving that point gains clearance. Apart, the distance: the
/// least of the ends' distances to the polygon and the vertices' to the link. Crossing,
/// minus the depth, the shortest translation that separates them (separating axes: each
/// edge's outward normal, and the link's normal either way). Both reach 0 at touching, so
/// the residual is continuous.
pub fn link_clearance(poly: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2], [f64; 2]) {
    let (da, ga) = signed_distance(poly, a);
    let (db, gb) = signed_distance(poly, b);
    let n = poly.len();
    let crossing =
        da <= 0.0 || db <= 0.0 || (0..n).any(|i| meets(a, b, poly[i], poly[(i + 1) % n]));
    if crossing {
        return depth(poly, a, b);
    }
    let mut best = if da <= db { (da, a, ga) } else { (db, b, gb) };
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    for v in poly {
        let t = (((v[0] - a[0]) * ex + (v[1] - a[1]) * ey) / len2).clamp(0.0, 1.0);
        let q = [a[0] + t * ex, a[1] + t * ey];
        let (dx, dy) = (q[0] - v[0], q[1] - v[1]);
        let d = dx.hypot(dy);
        if d < best.0 {
            best = (d, q, [dx / d, dy / d]);
        }
    }
    best
}

/// The sampler's own test of a link meeting an edge (`geometry::segments_intersect`, exact
/// on f32), so that crossing means what it means to F3.
fn meets(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let f = |p: [f64; 2]| [p[0] as f32, p[1] as f32];
    segments_intersect(f(a), f(b), f(c), f(d), 0.0)
}

/// Minus the separating depth of a link that crosses the polygon (see [`link_clearance`]).
fn depth(poly: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2], [f64; 2]) {
    let n = poly.len();
    let dot = |u: [f64; 2], v: [f64; 2]| u[0] * v[0] + u[1] * v[1];
    let mut best = (f64::INFINITY, a, [0.0, 0.0]);
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        let len = (q[0] - p[0]).hypot(q[1] - p[1]);
        let normal = [(q[1] - p[1]) / len, -(q[0] - p[0]) / len];
        // Move the link out along the normal until its lower end clears the edge's line.
        let (low, end) = if dot(normal, a) <= dot(normal, b) {
            (dot(normal, a), a)
        } else {
            (dot(normal, b), b)
        };
        let d = dot(normal, p) - low;
        if d < best.0 {
            best = (d, end, normal);
        }
    }
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len = ex.hypot(ey);
    for m in [[-ey / len, ex / len], [ey / len, -ex / len]] {
        // Move the link along m until every vertex lies behind its line; the point that
        // moves is the foot of the last vertex to pass.
        let v = poly
            .iter()
            .copied()
            .max_by(|u, w| dot(m, *u).total_cmp(&dot(m, *w)))
            .expect("a polygon has vertices");
        let d = dot(m, v) - dot(m, a);
        if d < best.0 {
            let t = ((v[0] - a[0]) * ex + (v[1] - a[1]) * ey) / (len * len);
            best = (d, [a[0] + t * ex, a[1] + t * ey], m);
        }
    }
    (-best.0, best.1, best.2)
}
