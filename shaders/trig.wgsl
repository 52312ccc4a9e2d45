// sin and cos: twin of src/arm/mod.rs (sin_cos, sin_cos_by::<Rounded>). The polynomial and
// its constants are the Rust's, bit for bit (tests/shaders.rs checks them). Shared by the
// planar kernel and the spatial one.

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

// sin_cos with every multiply-add a plain multiply, then a plain add (the Rust's
// sin_cos_by::<Rounded>): what the spatial kernel uses, as lavapipe rounds fma() so too.
fn sin_cos_rounded(a: f32) -> vec2<f32> {
    let k = floor(a * TWO_OVER_PI + 0.5);
    var r = -k * PIO2_HI + a;
    r = -k * PIO2_MID + r;
    r = -k * PIO2_LO + r;
    let z = r * r;
    let s = ((S3 * z + S2) * z + S1) * (z * r) + r;
    let c = ((C3 * z + C2) * z + C1) * (z * z) + (-0.5 * z + 1.0);
    let q = i32(k) & 3;
    let odd = (q & 1) == 1;
    let sin = select(s, c, odd);
    let cos = select(c, s, odd);
    return vec2<f32>(select(sin, -sin, (q & 2) == 2), select(cos, -cos, ((q + 1) & 2) == 2));
}
