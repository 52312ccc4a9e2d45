// Forward kinematics: twin of src/arm.rs (sin_cos, forward_f32, the latter called `fk` as
// in src/sampling/kernel.rs). The polynomial and its constants are the Rust's, bit for bit
// (tests/shaders.rs checks them).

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
