use super::*;
use crate::arm::sin_cos;
use crate::sampling::stream::{counter, stream_key, threefry4x32_20};

use crate::sampling::lanes::{F, U};

/// `vector::threefry` and `vector::sin_cos` against their scalar twins, bit for bit, for
/// one width; `tf` and `sc` are those functions as compiled for a kernel's features.
fn lanes_match_scalar<const W: usize>(
    tf: impl Fn([U<W>; 4], [u32; 4]) -> [U<W>; 4],
    sc: impl Fn(F<W>) -> (F<W>, F<W>),
) {
    let key = stream_key([0x1234_5678, 0x9abc_def0]);
    for base in [0u64, 1 << 20, (1 << 32) - 3, u64::MAX - 20] {
        let idx: [u64; W] = std::array::from_fn(|l| base.wrapping_add(l as u64));
        let c = [
            U(idx.map(|i| i as u32)),
            U(idx.map(|i| (i >> 32) as u32)),
            U::splat(3),
            U::splat(1),
        ];
        let r = tf(c, key);
        for l in 0..W {
            let s = threefry4x32_20(counter(idx[l], 3, 1), key);
            for w in 0..4 {
                assert_eq!(r[w].0[l], s[w]);
            }
        }
    }
    let mut a = -15.0f32;
    while a < 15.0 {
        let v = F(std::array::from_fn(|l| a + l as f32 * 1.1e-3));
        let (sv, cv) = sc(v);
        for l in 0..W {
            let x = v.0[l];
            let (s, c) = sin_cos(x);
            assert_eq!(sv.0[l].to_bits(), s.to_bits(), "sin({x})");
            assert_eq!(cv.0[l].to_bits(), c.to_bits(), "cos({x})");
        }
        a += 7.7e-3;
    }
}

/// The lanes compiled for this build's baseline, where `mul_add` may be a library call:
/// the source itself, whatever the CPU.
#[test]
fn baseline_lanes_match_scalar_bits() {
    lanes_match_scalar::<4>(vector::threefry, vector::sin_cos);
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod x86 {
    use super::super::vector;
    use crate::sampling::lanes::{F, U};

    #[target_feature(enable = "avx2,fma")]
    fn threefry8(c: [U<8>; 4], key: [u32; 4]) -> [U<8>; 4] {
        vector::threefry(c, key)
    }
    #[target_feature(enable = "avx2,fma")]
    fn sin_cos8(a: F<8>) -> (F<8>, F<8>) {
        vector::sin_cos(a)
    }
    #[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
    fn sin_cos16(a: F<16>) -> (F<16>, F<16>) {
        vector::sin_cos(a)
    }

    // The build script sets `cpu_avx2` and `cpu_avx512` from the CPU that builds (and so
    // runs) the tests; a kernel the CPU lacks shows as ignored, not as passed.
    #[test]
    #[cfg_attr(not(cpu_avx2), ignore = "this CPU lacks AVX2 or FMA")]
    fn avx2_lanes_match_scalar_bits() {
        assert!(super::Kernel::Avx2x8.supported());
        // SAFETY: the CPU has the features (checked above).
        super::lanes_match_scalar::<8>(
            |c, k| unsafe { threefry8(c, k) },
            |a| unsafe { sin_cos8(a) },
        );
    }

    #[test]
    #[cfg_attr(not(cpu_avx512), ignore = "this CPU lacks AVX-512")]
    fn avx512_lanes_match_scalar_bits() {
        assert!(super::Kernel::Avx512x16.supported());
        // The stream at 16 lanes as the source compiles it for the baseline: LLVM takes
        // minutes and gigabytes over a lone 16-lane Threefry compiled for AVX-512 (the
        // executor test below holds `run_avx512`'s stream to the scalar one instead).
        // SAFETY: the CPU has the features (checked above).
        super::lanes_match_scalar::<16>(vector::threefry, |a| unsafe { sin_cos16(a) });
    }
}

#[test]
fn kernels_are_chosen_by_what_the_cpu_has() {
    let k = Kernel::detect();
    assert!(k.supported());
    assert_eq!(k, Kernel::at_most(16));
    assert_eq!(Kernel::at_most(1), Kernel::Scalar);
    assert_eq!(CpuSampler::new(1).kernel(), k);
    assert_eq!(cfg!(cpu_avx512), Kernel::Avx512x16.supported());
    assert_eq!(cfg!(cpu_avx2), Kernel::Avx2x8.supported());
    if !Kernel::Avx512x16.supported() {
        assert_eq!(
            CpuSampler::new(1).with_lanes(16).kernel(),
            Kernel::at_most(8)
        );
    }
}

/// The whole SIMD executor against the scalar kernel, candidate for candidate.
#[test]
fn executor_matches_scalar_kernel() {
    use crate::sampling::kernel::{Source, Verdict, evaluate};
    use crate::scenario::{Grid, builtin};
    for name in ["obstacle", "free"] {
        let s = builtin(name).unwrap();
        let grid = Grid::new(&s);
        let p = crate::sampling::Params::new(&s, &grid, 9);
        let active: Vec<u32> = grid.active.iter().map(|&a| a as u32).collect();
        let thresholds = vec![f32::NEG_INFINITY; grid.len()];
        let t = Tables {
            params: &p,
            active: &active,
            boxes: &[],
            thresholds: &thresholds,
        };
        let first = (1u64 << 32) - 50_000;
        let count = 200_003;
        let batch = SampleBatch {
            stream: 0,
            draw: Draw::Range { first, count },
        };
        // Every kernel this CPU runs, in one binary, against the scalar kernel.
        let kernels: Vec<Kernel> = Kernel::ALL.into_iter().filter(|k| k.supported()).collect();
        let runs: Vec<_> = kernels
            .iter()
            .map(|k| {
                let mut s = CpuSampler::new(2);
                s.kernel = *k;
                let mut c = s.run(&t, &batch).candidates;
                c.sort_by_key(|c| c.index);
                c
            })
            .collect();
        let scalar = runs.last().expect("the scalar kernel runs everywhere");
        for (k, r) in kernels.iter().zip(&runs) {
            assert_eq!(r, scalar, "{name}: {} vs scalar", k.name());
        }
        let got = &runs[0];
        let want: Vec<u64> = (first..first + count)
            .filter(|&i| {
                evaluate(&p, 0, i, Source::Limits, &active, &[]).verdict == Verdict::Feasible
            })
            .collect();
        assert_eq!(
            got.iter().map(|c| c.index).collect::<Vec<_>>(),
            want,
            "{name}"
        );
        for c in got.iter().take(2000) {
            let o = evaluate(&p, 0, c.index, Source::Limits, &active, &[]);
            assert_eq!(o.fitness.to_bits(), c.fitness.to_bits());
            assert_eq!(o.pose.beta, c.beta);
            assert_eq!(o.tile as u32, c.tile);
        }
    }
}
