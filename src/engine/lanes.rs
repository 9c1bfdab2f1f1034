//! Numbers that are one value (`f64`) or two side by side (`Pair`), for the force law.
//!
//! The rigid skip's right-hand side solves the force law of both plates at every stage that has
//! both in contact (85 % of the datum skip's stages), and the two solves are independent: the
//! same arithmetic on different numbers. Written once over [`Lane`], the force law's fast path
//! runs on one value for a single event and on a [`Pair`] for two plates, where each operation
//! is one SSE2 instruction for both (x86-64 always has SSE2; elsewhere a pair is two scalar
//! operations). SSE2's arithmetic is IEEE 754 like the scalar unit's and nothing is fused or
//! reordered, so each lane of a pair is the scalar answer to the bit.
//!
//! Control flow cannot be shared the same way: a test on a pair gives a [`Lane::Mask`], and the
//! callers of a pair take their fast path only when it holds in both lanes (otherwise they solve
//! the two one at a time).

use std::ops::{Add, Div, Mul, Neg, Sub};

/// The arithmetic the force law's fast path needs, on one value or on a pair.
pub(crate) trait Lane:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + Neg<Output = Self>
{
    /// The outcome of a comparison: `bool` for one value, one flag per lane for a pair.
    type Mask: Copy;
    /// Every lane equal to `x`.
    fn splat(x: f64) -> Self;
    /// `|x|`.
    fn abs(self) -> Self;
    /// The magnitude of `self` with the sign of `sign` (bitwise, as `f64::copysign`).
    fn copysign(self, sign: Self) -> Self;
    /// The larger of the two; `other` must not be NaN (it is a constant where this is used).
    fn max(self, other: Self) -> Self;
    /// `self < other`.
    fn lt(self, other: Self) -> Self::Mask;
    /// `self <= other`.
    fn le(self, other: Self) -> Self::Mask;
    /// `self > other`.
    fn gt(self, other: Self) -> Self::Mask;
    /// `self != other` (true for NaN, as `!=`).
    fn ne(self, other: Self) -> Self::Mask;
    /// Finite: neither infinite nor NaN.
    fn is_finite(self) -> Self::Mask;
    /// A normal number (as `f64::is_normal`).
    fn is_normal(self) -> Self::Mask;
    /// `if mask { yes } else { no }`, lane by lane.
    fn select(mask: Self::Mask, yes: Self, no: Self) -> Self;
    /// Both masks.
    fn and(a: Self::Mask, b: Self::Mask) -> Self::Mask;
    /// Whether the mask holds in every lane.
    fn all(mask: Self::Mask) -> bool;
}

impl Lane for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn copysign(self, sign: Self) -> Self {
        f64::copysign(self, sign)
    }
    #[inline(always)]
    fn max(self, other: Self) -> Self {
        f64::max(self, other)
    }
    #[inline(always)]
    fn lt(self, other: Self) -> bool {
        self < other
    }
    #[inline(always)]
    fn le(self, other: Self) -> bool {
        self <= other
    }
    #[inline(always)]
    fn gt(self, other: Self) -> bool {
        self > other
    }
    #[inline(always)]
    fn ne(self, other: Self) -> bool {
        self != other
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn is_normal(self) -> bool {
        f64::is_normal(self)
    }
    #[inline(always)]
    fn select(mask: bool, yes: Self, no: Self) -> Self {
        if mask {
            yes
        } else {
            no
        }
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a && b
    }
    #[inline(always)]
    fn all(mask: bool) -> bool {
        mask
    }
}

pub(crate) use pair::Pair;

#[cfg(target_arch = "x86_64")]
mod pair {
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Runs SSE2 intrinsics, which Rust marks `unsafe` because they need the `sse2` target
    /// feature.
    macro_rules! sse2 {
        ($e:expr) => {
            // SAFETY: SSE2 is part of the x86-64 baseline: every x86-64 processor has it, and
            // the compiler enables it for every x86-64 target.
            unsafe { $e }
        };
    }

    /// Two `f64` in one SSE2 register.
    #[derive(Clone, Copy)]
    pub(crate) struct Pair(__m128d);

    impl Pair {
        /// The pair `[a, b]`.
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> Pair {
            Pair(sse2!(_mm_set_pd(b, a)))
        }
        /// Its two values.
        #[inline(always)]
        pub(crate) fn lanes(self) -> [f64; 2] {
            sse2!([_mm_cvtsd_f64(self.0), _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0))])
        }
    }

    /// The sign bit of both lanes.
    #[inline(always)]
    fn sign_mask() -> __m128d {
        sse2!(_mm_set1_pd(-0.0))
    }

    macro_rules! operator {
        ($trait:ident, $method:ident, $intrinsic:ident) => {
            impl $trait for Pair {
                type Output = Pair;
                #[inline(always)]
                fn $method(self, other: Pair) -> Pair {
                    Pair(sse2!($intrinsic(self.0, other.0)))
                }
            }
        };
    }
    operator!(Add, add, _mm_add_pd);
    operator!(Sub, sub, _mm_sub_pd);
    operator!(Mul, mul, _mm_mul_pd);
    operator!(Div, div, _mm_div_pd);

    impl Neg for Pair {
        type Output = Pair;
        #[inline(always)]
        fn neg(self) -> Pair {
            Pair(sse2!(_mm_xor_pd(self.0, sign_mask())))
        }
    }

    impl Lane for Pair {
        type Mask = __m128d;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Pair(sse2!(_mm_set1_pd(x)))
        }
        #[inline(always)]
        fn abs(self) -> Self {
            Pair(sse2!(_mm_andnot_pd(sign_mask(), self.0)))
        }
        #[inline(always)]
        fn copysign(self, sign: Self) -> Self {
            let magnitude = sse2!(_mm_andnot_pd(sign_mask(), self.0));
            Pair(sse2!(_mm_or_pd(magnitude, _mm_and_pd(sign_mask(), sign.0))))
        }
        #[inline(always)]
        fn max(self, other: Self) -> Self {
            // maxpd returns its second operand when either is NaN: `f64::max` for a non-NaN
            // `other`.
            Pair(sse2!(_mm_max_pd(self.0, other.0)))
        }
        #[inline(always)]
        fn lt(self, other: Self) -> __m128d {
            sse2!(_mm_cmplt_pd(self.0, other.0))
        }
        #[inline(always)]
        fn le(self, other: Self) -> __m128d {
            sse2!(_mm_cmple_pd(self.0, other.0))
        }
        #[inline(always)]
        fn gt(self, other: Self) -> __m128d {
            sse2!(_mm_cmpgt_pd(self.0, other.0))
        }
        #[inline(always)]
        fn ne(self, other: Self) -> __m128d {
            sse2!(_mm_cmpneq_pd(self.0, other.0))
        }
        #[inline(always)]
        fn is_finite(self) -> __m128d {
            sse2!(_mm_cmplt_pd(self.abs().0, _mm_set1_pd(f64::INFINITY)))
        }
        #[inline(always)]
        fn is_normal(self) -> __m128d {
            let magnitude = self.abs().0;
            sse2!(_mm_and_pd(
                _mm_cmpge_pd(magnitude, _mm_set1_pd(f64::MIN_POSITIVE)),
                _mm_cmplt_pd(magnitude, _mm_set1_pd(f64::INFINITY)),
            ))
        }
        #[inline(always)]
        fn select(mask: __m128d, yes: Self, no: Self) -> Self {
            Pair(sse2!(_mm_or_pd(_mm_and_pd(mask, yes.0), _mm_andnot_pd(mask, no.0))))
        }
        #[inline(always)]
        fn and(a: __m128d, b: __m128d) -> __m128d {
            sse2!(_mm_and_pd(a, b))
        }
        #[inline(always)]
        fn all(mask: __m128d) -> bool {
            sse2!(_mm_movemask_pd(mask)) == 0b11
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod pair {
    use super::Lane;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Two `f64`, operated on one after the other (no SSE2 on this target).
    #[derive(Clone, Copy)]
    pub(crate) struct Pair([f64; 2]);

    impl Pair {
        /// The pair `[a, b]`.
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> Pair {
            Pair([a, b])
        }
        /// Its two values.
        #[inline(always)]
        pub(crate) fn lanes(self) -> [f64; 2] {
            self.0
        }
        #[inline(always)]
        fn map(self, f: impl Fn(f64) -> f64) -> Pair {
            Pair([f(self.0[0]), f(self.0[1])])
        }
        #[inline(always)]
        fn zip(self, other: Pair, f: impl Fn(f64, f64) -> f64) -> Pair {
            Pair([f(self.0[0], other.0[0]), f(self.0[1], other.0[1])])
        }
        #[inline(always)]
        fn test(self, other: Pair, f: impl Fn(f64, f64) -> bool) -> [bool; 2] {
            [f(self.0[0], other.0[0]), f(self.0[1], other.0[1])]
        }
    }

    macro_rules! operator {
        ($trait:ident, $method:ident, $op:tt) => {
            impl $trait for Pair {
                type Output = Pair;
                #[inline(always)]
                fn $method(self, other: Pair) -> Pair {
                    self.zip(other, |a, b| a $op b)
                }
            }
        };
    }
    operator!(Add, add, +);
    operator!(Sub, sub, -);
    operator!(Mul, mul, *);
    operator!(Div, div, /);

    impl Neg for Pair {
        type Output = Pair;
        #[inline(always)]
        fn neg(self) -> Pair {
            self.map(|a| -a)
        }
    }

    impl Lane for Pair {
        type Mask = [bool; 2];
        #[inline(always)]
        fn splat(x: f64) -> Self {
            Pair([x, x])
        }
        #[inline(always)]
        fn abs(self) -> Self {
            self.map(f64::abs)
        }
        #[inline(always)]
        fn copysign(self, sign: Self) -> Self {
            self.zip(sign, f64::copysign)
        }
        #[inline(always)]
        fn max(self, other: Self) -> Self {
            self.zip(other, f64::max)
        }
        #[inline(always)]
        fn lt(self, other: Self) -> [bool; 2] {
            self.test(other, |a, b| a < b)
        }
        #[inline(always)]
        fn le(self, other: Self) -> [bool; 2] {
            self.test(other, |a, b| a <= b)
        }
        #[inline(always)]
        fn gt(self, other: Self) -> [bool; 2] {
            self.test(other, |a, b| a > b)
        }
        #[inline(always)]
        fn ne(self, other: Self) -> [bool; 2] {
            self.test(other, |a, b| a != b)
        }
        #[inline(always)]
        fn is_finite(self) -> [bool; 2] {
            [self.0[0].is_finite(), self.0[1].is_finite()]
        }
        #[inline(always)]
        fn is_normal(self) -> [bool; 2] {
            [self.0[0].is_normal(), self.0[1].is_normal()]
        }
        #[inline(always)]
        fn select(mask: [bool; 2], yes: Self, no: Self) -> Self {
            Pair([if mask[0] { yes.0[0] } else { no.0[0] }, if mask[1] { yes.0[1] } else { no.0[1] }])
        }
        #[inline(always)]
        fn and(a: [bool; 2], b: [bool; 2]) -> [bool; 2] {
            [a[0] && b[0], a[1] && b[1]]
        }
        #[inline(always)]
        fn all(mask: [bool; 2]) -> bool {
            mask[0] && mask[1]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane of a pair's operation is the scalar operation to the bit, including the
    /// awkward values (signed zeros, subnormals, infinities, NaN where `Lane` allows it).
    #[test]
    fn a_pair_computes_what_two_scalars_do() {
        let values = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            1e-310,
            -1e-310,
            3.0e300,
            f64::INFINITY,
            -f64::INFINITY,
            f64::NAN,
            0.1,
            7.0,
        ];
        let bits = |x: f64| if x.is_nan() { u64::MAX } else { x.to_bits() };
        for &a in &values {
            for &b in &values {
                let (x, y) = (Pair::new(a, b), Pair::new(b, a));
                let check = |pair: Pair, scalar: [f64; 2], what: &str| {
                    let lanes = pair.lanes();
                    assert_eq!(
                        [bits(lanes[0]), bits(lanes[1])],
                        [bits(scalar[0]), bits(scalar[1])],
                        "{what} of {a}, {b}"
                    );
                };
                check(x + y, [a + b, b + a], "sum");
                check(x - y, [a - b, b - a], "difference");
                check(x * y, [a * b, b * a], "product");
                check(x / y, [a / b, b / a], "quotient");
                check(-x, [-a, -b], "negation");
                check(x.abs(), [a.abs(), b.abs()], "abs");
                check(x.copysign(y), [a.copysign(b), b.copysign(a)], "copysign");
                check(x.max(Pair::splat(1.0)), [a.max(1.0), b.max(1.0)], "max");
                let mask_lanes = |m: <Pair as Lane>::Mask| {
                    let chosen = Pair::select(m, Pair::splat(1.0), Pair::splat(0.0)).lanes();
                    [chosen[0] == 1.0, chosen[1] == 1.0]
                };
                assert_eq!(mask_lanes(x.lt(y)), [a < b, b < a]);
                assert_eq!(mask_lanes(x.le(y)), [a <= b, b <= a]);
                assert_eq!(mask_lanes(x.gt(y)), [a > b, b > a]);
                assert_eq!(mask_lanes(x.ne(y)), [a != b, b != a]);
                assert_eq!(mask_lanes(x.is_finite()), [a.is_finite(), b.is_finite()]);
                assert_eq!(mask_lanes(x.is_normal()), [a.is_normal(), b.is_normal()]);
                assert_eq!(Pair::all(x.le(y)), a <= b && b <= a);
            }
        }
    }
}
