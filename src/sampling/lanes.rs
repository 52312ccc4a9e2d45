//! Fixed-width lanes as plain arrays, for the CPU sampler's vector kernels.
//!
//! Every operation is a lane-wise loop marked `#[inline(always)]`. Inlined into a
//! `#[target_feature]` function (see `cpu.rs`), LLVM turns each loop into one vector
//! instruction of that function's width, and `mul_add` into a hardware fma, so one source
//! serves AVX-512, AVX2 and any other CPU, chosen at run time. A SIMD library that picks its
//! instructions when it is compiled (`wide`) would tie the binary to the build machine's CPU.
//!
//! Masks are lanes of all-ones or all-zeros bits, as the hardware's compares give them, so
//! that selects are bit operations.

use std::ops::{Add, AddAssign, BitAnd, BitOr, BitXor, Mul, Neg, Shl, Shr, Sub};

/// W lanes of f32.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F<const W: usize>(pub [f32; W]);
/// W lanes of i32.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct I<const W: usize>(pub [i32; W]);
/// W lanes of u32 (also the bits of masks).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct U<const W: usize>(pub [u32; W]);

/// Applies `f` lane by lane.
#[inline(always)]
fn map<A: Copy, B, const W: usize>(a: [A; W], f: impl Fn(A) -> B) -> [B; W] {
    std::array::from_fn(|l| f(a[l]))
}

/// Applies `f` lane by lane to two vectors.
#[inline(always)]
fn zip<A: Copy, B: Copy, C, const W: usize>(a: [A; W], b: [B; W], f: impl Fn(A, B) -> C) -> [C; W] {
    std::array::from_fn(|l| f(a[l], b[l]))
}

macro_rules! binary {
    ($ty:ident, $tr:ident, $m:ident, $op:expr) => {
        impl<const W: usize> $tr for $ty<W> {
            type Output = Self;
            #[inline(always)]
            fn $m(self, o: Self) -> Self {
                $ty(zip(self.0, o.0, $op))
            }
        }
    };
}

binary!(F, Add, add, |a, b| a + b);
binary!(F, Sub, sub, |a, b| a - b);
binary!(F, Mul, mul, |a, b| a * b);
binary!(I, Add, add, |a: i32, b| a.wrapping_add(b));
binary!(I, Sub, sub, |a: i32, b| a.wrapping_sub(b));
binary!(I, Mul, mul, |a: i32, b| a.wrapping_mul(b));
binary!(I, BitAnd, bitand, |a, b| a & b);
binary!(U, Add, add, |a: u32, b| a.wrapping_add(b));
binary!(U, BitAnd, bitand, |a, b| a & b);
binary!(U, BitOr, bitor, |a, b| a | b);
binary!(U, BitXor, bitxor, |a, b| a ^ b);

impl<const W: usize> AddAssign for F<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const W: usize> AddAssign for U<W> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const W: usize> Neg for F<W> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F(map(self.0, |a| -a))
    }
}

impl<const W: usize> Shl<u32> for U<W> {
    type Output = Self;
    #[inline(always)]
    fn shl(self, r: u32) -> Self {
        U(map(self.0, |a| a << r))
    }
}

impl<const W: usize> Shr<u32> for U<W> {
    type Output = Self;
    #[inline(always)]
    fn shr(self, r: u32) -> Self {
        U(map(self.0, |a| a >> r))
    }
}

impl<const W: usize> Shl<u32> for I<W> {
    type Output = Self;
    #[inline(always)]
    fn shl(self, r: u32) -> Self {
        I(map(self.0, |a| a << r))
    }
}

impl<const W: usize> F<W> {
    #[inline(always)]
    pub fn splat(v: f32) -> Self {
        F([v; W])
    }

    /// self * m + a with one rounding, as `f32::mul_add` (and the scalar kernel) does.
    #[inline(always)]
    pub fn mul_add(self, m: Self, a: Self) -> Self {
        F(std::array::from_fn(|l| self.0[l].mul_add(m.0[l], a.0[l])))
    }

    #[inline(always)]
    pub fn floor(self) -> Self {
        F(map(self.0, f32::floor))
    }

    /// Lanes holding whole numbers of magnitude below 2^22 (as after `floor`), as i32:
    /// adding 1.5 * 2^23 puts such a number, exactly, in the low bits of the mantissa, one
    /// vector add and subtract (a saturating `as` goes lane by lane). Other lanes give
    /// garbage, which callers mask.
    #[inline(always)]
    pub fn whole_to_int(self) -> I<W> {
        const MAGIC: f32 = 12_582_912.0;
        I(map(self.0, |a| {
            ((a + MAGIC).to_bits() as i32).wrapping_sub(MAGIC.to_bits() as i32)
        }))
    }

    #[inline(always)]
    pub fn from_int(v: I<W>) -> Self {
        F(map(v.0, |a| a as f32))
    }

    #[inline(always)]
    pub fn to_bits(self) -> U<W> {
        U(map(self.0, f32::to_bits))
    }

    #[inline(always)]
    pub fn simd_ge(self, o: Self) -> U<W> {
        U(zip(self.0, o.0, |a, b| if a >= b { !0 } else { 0 }))
    }

    #[inline(always)]
    pub fn simd_le(self, o: Self) -> U<W> {
        U(zip(self.0, o.0, |a, b| if a <= b { !0 } else { 0 }))
    }
}

impl<const W: usize> I<W> {
    #[inline(always)]
    pub fn splat(v: i32) -> Self {
        I([v; W])
    }

    /// All-ones where equal.
    #[inline(always)]
    pub fn simd_eq(self, o: Self) -> U<W> {
        U(zip(self.0, o.0, |a, b| if a == b { !0 } else { 0 }))
    }

    #[inline(always)]
    pub fn to_bits(self) -> U<W> {
        U(map(self.0, |a| a as u32))
    }
}

impl<const W: usize> U<W> {
    #[inline(always)]
    pub fn splat(v: u32) -> Self {
        U([v; W])
    }

    #[inline(always)]
    pub fn to_int(self) -> I<W> {
        I(map(self.0, |a| a as i32))
    }

    #[inline(always)]
    pub fn to_float(self) -> F<W> {
        F(map(self.0, f32::from_bits))
    }

    #[inline(always)]
    pub fn rotate_left(self, r: u32) -> Self {
        U(map(self.0, |a| a.rotate_left(r)))
    }

    /// As a mask: `a` where the lane's bits are set, else `b`.
    #[inline(always)]
    pub fn select(self, a: F<W>, b: F<W>) -> F<W> {
        ((self & a.to_bits()) | (!self & b.to_bits())).to_float()
    }

    /// As a mask: bit l set where lane l is.
    #[inline(always)]
    pub fn to_bitmask(self) -> u32 {
        let mut m = 0;
        for l in 0..W {
            m |= (self.0[l] >> 31) << l;
        }
        m
    }
}

impl<const W: usize> std::ops::Not for U<W> {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        U(map(self.0, |a| !a))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_select_and_count_lanes() {
        let a = F([1.0, -2.0, 3.0, 0.0]);
        let m = a.simd_ge(F::splat(0.5));
        assert_eq!(m.0, [!0, 0, !0, 0]);
        assert_eq!(m.to_bitmask(), 0b0101);
        assert_eq!(m.select(a, F::splat(9.0)).0, [1.0, 9.0, 3.0, 9.0]);
        assert_eq!(a.simd_le(F::splat(0.0)).to_bitmask(), 0b1010);
    }

    #[test]
    fn mul_add_rounds_once() {
        // 1 + 2^-23 squared is 1 + 2^-22 + 2^-46: the separate multiply loses the last term.
        let x = 1.0 + f32::EPSILON;
        let r = F([x]).mul_add(F([x]), F([-(1.0 + 2.0 * f32::EPSILON)]));
        assert_eq!(r.0[0], x.mul_add(x, -(1.0 + 2.0 * f32::EPSILON)));
        assert!(r.0[0] > 0.0);
    }

    #[test]
    fn integer_lanes_wrap_as_u32_does() {
        let u = U([u32::MAX, 1, 0x8000_0001]);
        assert_eq!((u + U::splat(2)).0, [1, 3, 0x8000_0003]);
        assert_eq!(u.rotate_left(1).0, [u32::MAX, 2, 3]);
        assert_eq!((I([i32::MIN, 5]) - I::splat(1)).0, [i32::MAX, 4]);
        let whole = [-4_194_303.0f32, -3.0, -0.0, 0.0, 2.0, 4_194_303.0];
        assert_eq!(F(whole).whole_to_int().0, whole.map(|a| a as i32));
    }
}
