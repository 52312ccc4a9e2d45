// The counter-based random stream: twin of src/sampling/stream.rs, function for function
// (threefry4x32_20, stream_key, counter, angle_from_bits, draw_angles). The angles of a
// sample are a pure function of (seed, stream, sample index), so the GPU draws the very
// angles the CPU draws.

const THREEFRY_PARITY: u32 = 0x1BD11BDAu;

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
// drawn). Four named blocks rather than an array: an array indexed in a loop would live in
// memory on lavapipe. Four hold MAX_LINKS angles:
const_assert MAX_LINKS <= 16u;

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

// Draws the angles of sample `index` into `beta` (kernel.wgsl), each from its centre and
// half range (`source_box` of passes.wgsl).
fn draw_angles(key: vec2<u32>, stream: u32, index: vec2<u32>, source: i32) {
    let b = draw_blocks(key, stream, index);
    for (var i = 0u; i < N_LINKS; i++) {
        let box = source_box(source, i);
        beta[i] = angle_from_bits(bits_of(b, i), box.x, box.y);
    }
}
