//! The counter-based random stream (twin of `philox4x32_10` and `angle_from_bits` in
//! `shaders/sample.wgsl`): the angles of a sample are a pure function of
//! (seed, stream, sample index), so any executor, thread count or batch order draws the
//! same samples, and a CPU and a GPU run can be compared sample by sample.

pub const PHILOX_M0: u32 = 0xD251_1F53;
pub const PHILOX_M1: u32 = 0xCD9E_8D57;
pub const PHILOX_W0: u32 = 0x9E37_79B9;
pub const PHILOX_W1: u32 = 0xBB67_AE85;

#[inline(always)]
fn mulhilo(a: u32, b: u32) -> (u32, u32) {
    let p = a as u64 * b as u64;
    ((p >> 32) as u32, p as u32)
}

/// Philox4x32-10 (Salmon et al. 2011), as Random123 defines it.
#[inline(always)]
pub fn philox4x32_10(mut ctr: [u32; 4], key: [u32; 2]) -> [u32; 4] {
    let (mut k0, mut k1) = (key[0], key[1]);
    for round in 0..10 {
        if round > 0 {
            k0 = k0.wrapping_add(PHILOX_W0);
            k1 = k1.wrapping_add(PHILOX_W1);
        }
        let (hi0, lo0) = mulhilo(PHILOX_M0, ctr[0]);
        let (hi1, lo1) = mulhilo(PHILOX_M1, ctr[2]);
        ctr = [hi1 ^ ctr[1] ^ k0, lo1, hi0 ^ ctr[3] ^ k1, lo0];
    }
    ctr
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
        let r = philox4x32_10(counter(index, stream, block as u32), key);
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
    fn philox_known_answers() {
        // Random123's kat_vectors for philox4x32_10.
        assert_eq!(
            philox4x32_10([0; 4], [0; 2]),
            [0x6627e8d5, 0xe169c58d, 0xbc57ac4c, 0x9b00dbd8]
        );
        assert_eq!(
            philox4x32_10([u32::MAX; 4], [u32::MAX; 2]),
            [0x408f276d, 0x41c83b0e, 0xa20bc7c6, 0x6d5451fd]
        );
        assert_eq!(
            philox4x32_10(
                [0x243f6a88, 0x85a308d3, 0x13198a2e, 0x03707344],
                [0xa4093822, 0x299f31d0]
            ),
            [0xd16cfe09, 0x94fdcceb, 0x5001e420, 0x24126ea1]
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
