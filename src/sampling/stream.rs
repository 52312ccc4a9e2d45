//! The counter-based random stream (twin of `threefry4x32_20` and `angle_from_bits` in
//! `shaders/stream.wgsl`): the angles of a sample are a pure function of
//! (seed, stream, sample index), so any executor, thread count or batch order draws the
//! same samples, and a CPU and a GPU run can be compared sample by sample.

/// Skein's key-schedule parity constant.
pub const THREEFRY_PARITY: u32 = 0x1BD1_1BDA;
/// Rotations of Threefry-4x32, (word 1 or 3, word 3 or 1) for rounds r mod 8.
pub const THREEFRY_ROT: [[u32; 2]; 8] = [
    [10, 26],
    [11, 21],
    [13, 27],
    [23, 5],
    [6, 20],
    [17, 11],
    [25, 10],
    [18, 20],
];

/// Threefry4x32-20 (Salmon et al. 2011), as Random123 defines it: additions, rotations and
/// xors only, which every GPU and SIMD unit does at full rate (Philox needs the high word of
/// a 32-bit product, which core WGSL lacks: emulated, it cost the shader a third of its time).
#[inline(always)]
pub fn threefry4x32_20(ctr: [u32; 4], key: [u32; 4]) -> [u32; 4] {
    let ks = [
        key[0],
        key[1],
        key[2],
        key[3],
        THREEFRY_PARITY ^ key[0] ^ key[1] ^ key[2] ^ key[3],
    ];
    let mut x: [u32; 4] = std::array::from_fn(|i| ctr[i].wrapping_add(ks[i]));
    for r in 0..20 {
        let [ra, rb] = THREEFRY_ROT[r % 8];
        if r % 2 == 0 {
            x[0] = x[0].wrapping_add(x[1]);
            x[1] = x[1].rotate_left(ra) ^ x[0];
            x[2] = x[2].wrapping_add(x[3]);
            x[3] = x[3].rotate_left(rb) ^ x[2];
        } else {
            x[0] = x[0].wrapping_add(x[3]);
            x[3] = x[3].rotate_left(ra) ^ x[0];
            x[2] = x[2].wrapping_add(x[1]);
            x[1] = x[1].rotate_left(rb) ^ x[2];
        }
        if r % 4 == 3 {
            let q = (r + 1) / 4;
            for (i, w) in x.iter_mut().enumerate() {
                *w = w.wrapping_add(ks[(q + i) % 5]);
            }
            x[3] = x[3].wrapping_add(q as u32);
        }
    }
    x
}

/// The Threefry key of a seed's key: its two words, then two zero words.
#[inline(always)]
pub fn stream_key(key: [u32; 2]) -> [u32; 4] {
    [key[0], key[1], 0, 0]
}

/// The key of a seed: its two 32-bit halves.
pub fn seed_key(seed: u64) -> [u32; 2] {
    [seed as u32, (seed >> 32) as u32]
}

/// Counter of block `block` (four angles each) of sample `index` in `stream`.
#[inline(always)]
pub fn counter(index: u64, stream: u32, block: u32) -> [u32; 4] {
    [index as u32, (index >> 32) as u32, stream, block]
}

/// Maps 32 random bits to an angle in [center - half, center + half): the top 24 bits as an
/// exact f32 in [-1, 1), then one fma, so every executor rounds once and identically.
#[inline(always)]
pub fn angle_from_bits(bits: u32, center: f32, half: f32) -> f32 {
    let v = ((bits >> 8) as i32 - (1 << 23)) as f32 * (1.0 / (1u32 << 23) as f32);
    v.mul_add(half, center)
}

/// Draws the n angles of one sample into `beta`.
#[inline(always)]
pub fn draw_angles(
    key: [u32; 2],
    stream: u32,
    index: u64,
    center: &[f32],
    half: &[f32],
    beta: &mut [f32],
) {
    let n = beta.len();
    for block in 0..n.div_ceil(4) {
        let r = threefry4x32_20(counter(index, stream, block as u32), stream_key(key));
        for lane in 0..4 {
            let i = block * 4 + lane;
            if i < n {
                beta[i] = angle_from_bits(r[lane], center[i], half[i]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threefry_known_answers() {
        // Random123's kat_vectors for threefry4x32_20: counter, key, result.
        assert_eq!(
            threefry4x32_20([0; 4], [0; 4]),
            [0x9c6ca96a, 0xe17eae66, 0xfc10ecd4, 0x5256a7d8]
        );
        assert_eq!(
            threefry4x32_20([u32::MAX; 4], [u32::MAX; 4]),
            [0x2a881696, 0x57012287, 0xf6c7446e, 0xa16a6732]
        );
        assert_eq!(
            threefry4x32_20(
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0, 0x082efa98, 0xec4e6c89]
            ),
            [0x59cd1dbb, 0xb8879579, 0x86b5d00c, 0xac8b6d84]
        );
    }

    #[test]
    fn angles_cover_the_range_uniformly() {
        let key = seed_key(7);
        let mut hist = [0u32; 10];
        let mut beta = [0.0f32; 7];
        for i in 0..20_000u64 {
            draw_angles(key, 0, i, &[0.0; 7], &[2.0; 7], &mut beta);
            for b in beta {
                assert!((-2.0..2.0).contains(&b));
                hist[((b + 2.0) / 0.4) as usize] += 1;
            }
        }
        // 14 000 per bin expected; 5 sigma is about 600.
        for h in hist {
            assert!((13_400..14_600).contains(&h), "{hist:?}");
        }
    }

    #[test]
    fn bits_map_to_exact_ends() {
        assert_eq!(angle_from_bits(0, 0.0, 1.0), -1.0);
        assert_eq!(angle_from_bits(0x8000_0000, 0.5, 1.0), 0.5);
        assert!(angle_from_bits(u32::MAX, 0.0, 1.0) < 1.0);
    }
}
