//! Distances of segments, points, boxes and spheres in 3-D, for capsules (SPEC 11): written
//! once over [`Real`], so the f32 instance is the sampler's (twin of `shaders/capsule.wgsl`,
//! function for function; every multiply-add rounds twice, as lavapipe's fma() does, so the two
//! agree bit for bit) and the f64 instance is the checker's. A capsule is a segment and a radius; two meet when their segments are closer
//! than the radii's sum.

use std::ops::{Add, Mul, Neg, Sub};

/// The arithmetic the distances need, in f32 and f64.
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
{
    const ZERO: Self;
    const ONE: Self;
    const HALF: Self;
    /// self * b + c, rounded after the multiply and after the add.
    fn madd(self, b: Self, c: Self) -> Self;
    fn div(self, b: Self) -> Self;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn min(self, b: Self) -> Self;
    fn max(self, b: Self) -> Self;
}

macro_rules! real {
    ($t:ty) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const HALF: Self = 0.5;
            #[inline(always)]
            fn madd(self, b: Self, c: Self) -> Self {
                self * b + c
            }
            #[inline(always)]
            fn div(self, b: Self) -> Self {
                self / b
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn min(self, b: Self) -> Self {
                <$t>::min(self, b)
            }
            #[inline(always)]
            fn max(self, b: Self) -> Self {
                <$t>::max(self, b)
            }
        }
    };
}
real!(f32);
real!(f64);

pub type V3<T> = [T; 3];

#[inline(always)]
pub fn sub3<T: Real>(a: V3<T>, b: V3<T>) -> V3<T> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// p + d s, lane by lane.
#[inline(always)]
pub fn along<T: Real>(p: V3<T>, d: V3<T>, s: T) -> V3<T> {
    [d[0].madd(s, p[0]), d[1].madd(s, p[1]), d[2].madd(s, p[2])]
}

#[inline(always)]
pub fn dot3<T: Real>(a: V3<T>, b: V3<T>) -> T {
    a[0].madd(b[0], a[1].madd(b[1], a[2] * b[2]))
}

#[inline(always)]
fn clamp01<T: Real>(v: T) -> T {
    v.max(T::ZERO).min(T::ONE)
}

/// Squared distance between segments p1q1 and p2q2 (Ericson, Real-Time Collision
/// Detection, 5.1.9): the closest parameters, clamped to the segments; a segment of zero
/// length is its point.
#[inline(always)]
pub fn seg_seg_dist2<T: Real>(p1: V3<T>, q1: V3<T>, p2: V3<T>, q2: V3<T>) -> T {
    let d1 = sub3(q1, p1);
    let d2 = sub3(q2, p2);
    let r = sub3(p1, p2);
    let a = dot3(d1, d1);
    let e = dot3(d2, d2);
    let f = dot3(d2, r);
    let (mut s, mut t) = (T::ZERO, T::ZERO);
    if a <= T::ZERO && e <= T::ZERO {
        return dot3(r, r);
    }
    if a <= T::ZERO {
        t = clamp01(f.div(e));
    } else {
        let c = dot3(d1, r);
        if e <= T::ZERO {
            s = clamp01((-c).div(a));
        } else {
            let b = dot3(d1, d2);
            let denom = a.madd(e, -(b * b));
            if denom > T::ZERO {
                s = clamp01(b.madd(f, -(c * e)).div(denom));
            }
            t = b.madd(s, f).div(e);
            if t < T::ZERO {
                t = T::ZERO;
                s = clamp01((-c).div(a));
            } else if t > T::ONE {
                t = T::ONE;
                s = clamp01((b - c).div(a));
            }
        }
    }
    let g = sub3(along(p1, d1, s), along(p2, d2, t));
    dot3(g, g)
}

/// Squared distance from point p to segment ab.
#[inline(always)]
pub fn point_seg_dist2<T: Real>(p: V3<T>, a: V3<T>, b: V3<T>) -> T {
    let d = sub3(b, a);
    let w = sub3(p, a);
    let dd = dot3(d, d);
    let mut t = T::ZERO;
    if dd > T::ZERO {
        t = clamp01(dot3(w, d).div(dd));
    }
    let g = sub3(p, along(a, d, t));
    dot3(g, g)
}

/// Squared distance from point p to the box [lo, hi] (0 inside).
#[inline(always)]
pub fn point_box_dist2<T: Real>(p: V3<T>, lo: V3<T>, hi: V3<T>) -> T {
    let g: V3<T> = [
        p[0] - p[0].max(lo[0]).min(hi[0]),
        p[1] - p[1].max(lo[1]).min(hi[1]),
        p[2] - p[2].max(lo[2]).min(hi[2]),
    ];
    dot3(g, g)
}

/// Whether segment ab meets the box [lo, hi]: no separating axis among the box's three
/// and the three crossings of the segment with them (Ericson 5.3.3), without a division.
#[inline(always)]
pub fn segment_meets_box<T: Real>(a: V3<T>, b: V3<T>, lo: V3<T>, hi: V3<T>) -> bool {
    let h = T::HALF;
    let e = [
        (hi[0] - lo[0]) * h,
        (hi[1] - lo[1]) * h,
        (hi[2] - lo[2]) * h,
    ];
    let d = [(b[0] - a[0]) * h, (b[1] - a[1]) * h, (b[2] - a[2]) * h];
    // The segment's midpoint, from the box's centre.
    let m: V3<T> = std::array::from_fn(|k| (a[k] + b[k] - lo[k] - hi[k]) * h);
    let ad = [d[0].abs(), d[1].abs(), d[2].abs()];
    for k in 0..3 {
        if m[k].abs() > e[k] + ad[k] {
            return false;
        }
    }
    for (i, j) in [(1, 2), (2, 0), (0, 1)] {
        let cross = m[i].madd(d[j], -(m[j] * d[i]));
        if cross.abs() > e[i].madd(ad[j], e[j] * ad[i]) {
            return false;
        }
    }
    true
}

/// Whether the capsule (segment ab, radius r) meets the box [lo, hi]. The closest pair of
/// a segment and a box apart from it joins an end of the segment to the box, or the
/// segment to one of the box's 12 edges; a box far from the segment's bounds is skipped.
#[inline(always)]
pub fn capsule_meets_box<T: Real>(a: V3<T>, b: V3<T>, r: T, lo: V3<T>, hi: V3<T>) -> bool {
    for k in 0..3 {
        if a[k].max(b[k]) < lo[k] - r || a[k].min(b[k]) > hi[k] + r {
            return false;
        }
    }
    if segment_meets_box(a, b, lo, hi) {
        return true;
    }
    let r2 = r * r;
    if point_box_dist2(a, lo, hi) < r2 || point_box_dist2(b, lo, hi) < r2 {
        return true;
    }
    for k in 0..3 {
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        for c in 0..4 {
            let mut p = lo;
            p[i] = if c & 1 == 0 { lo[i] } else { hi[i] };
            p[j] = if c & 2 == 0 { lo[j] } else { hi[j] };
            let mut q = p;
            q[k] = hi[k];
            if seg_seg_dist2(a, b, p, q) < r2 {
                return true;
            }
        }
    }
    false
}
