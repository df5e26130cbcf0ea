//! Four-lane f64 vectors for the hot kernels (GMR, rollouts, DTW), and the choice between
//! their portable, AVX2+FMA and AVX-512 builds at run time ([`isa`]).
//!
//! Why a hand-written vector rather than `wide::f64x4`: `wide` picks its implementation
//! when the crate is compiled, and the release binary is built for baseline x86-64, so
//! there every f64x4 operation is two SSE2 instructions even on processors with 256-bit
//! units and FMA. Here a vector is
//! a plain `[f64; 4]` whose operations are lane loops marked `#[inline(always)]`: LLVM turns
//! them into two SSE2 instructions in ordinary code and into one AVX instruction inside a
//! function compiled with `#[target_feature(enable = "avx2,fma")]`. Each hot kernel is
//! written once, generic over [`Fma`] (whether `mul_add` is fused), and instantiated three
//! times: portable, inside such a function, and inside one compiled for AVX-512 as well
//! ([`Isa::Avx512`]: the same four-lane arithmetic with 32 registers, which the rollouts'
//! eight goals in flight need); [`isa`] selects one per call from the processor's features
//! (std caches the CPUID probe, so the check is a few loads). Why not eight-lane vectors
//! under AVX-512: every kernel and the path layout are built on four lanes, while the
//! registers alone are what the SPD step at many goals was short of (BENCHMARKS.md,
//! `spd_step`, measures the builds side by side; docs/design-notes.md says what was tried).
//!
//! The builds agree bit for bit except where a kernel asks for [`f64x4::mul_add`]:
//! the fused builds (AVX2+FMA, AVX-512) round it once where the portable one rounds twice
//! (within an ulp or so per operation; the kernels' tests compare the builds).

use std::cell::Cell;
use std::ops::{Add, AddAssign, Div, Mul, Sub};

/// Four f64 lanes; every operation is the scalar operation on each lane.
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(32))]
pub struct f64x4([f64; 4]);

/// A lane-wise comparison result, each lane all ones or all zeros as an x86 compare writes
/// it, so a comparison, a blend and [`Mask4::any`] are single instructions (a `[bool; 4]`
/// costs conversions on every use).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask4([u64; 4]);

/// Whether a kernel build fuses [`f64x4::mul_add`] (true only inside AVX2+FMA code, where
/// `f64::mul_add` is one instruction; elsewhere it would be a libm call).
pub trait Fma: Copy {
    const FUSED: bool;
}

/// The portable build: `mul_add` is a multiply and an add.
#[derive(Debug, Clone, Copy)]
pub struct Portable;

/// The AVX2+FMA build: `mul_add` is fused.
#[derive(Debug, Clone, Copy)]
pub struct Fused;

impl Fma for Portable {
    const FUSED: bool = false;
}

impl Fma for Fused {
    const FUSED: bool = true;
}

impl f64x4 {
    pub const ZERO: Self = Self([0.0; 4]);
    pub const ONE: Self = Self([1.0; 4]);

    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Self([v; 4])
    }

    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self([f(self.0[0]), f(self.0[1]), f(self.0[2]), f(self.0[3])])
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self([
            f(self.0[0], o.0[0]),
            f(self.0[1], o.0[1]),
            f(self.0[2], o.0[2]),
            f(self.0[3], o.0[3]),
        ])
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Mask4 {
        let m = |l: usize| (f(self.0[l], o.0[l]) as u64).wrapping_neg();
        Mask4([m(0), m(1), m(2), m(3)])
    }

    #[inline(always)]
    pub fn as_array_ref(&self) -> &[f64; 4] {
        &self.0
    }

    #[inline(always)]
    pub fn as_array_mut(&mut self) -> &mut [f64; 4] {
        &mut self.0
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    /// `self > o ? self : o` per lane (x86 `maxpd`): a NaN in `self` gives `o`.
    #[inline(always)]
    pub fn fast_max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }

    /// `self < o ? self : o` per lane (x86 `minpd`): a NaN in `self` gives `o`.
    #[inline(always)]
    pub fn fast_min(self, o: Self) -> Self {
        self.zip(o, |a, b| if a < b { a } else { b })
    }

    /// `self · m + a`, rounded once in the [`Fused`] build and twice in the [`Portable`] one.
    #[inline(always)]
    pub fn mul_add<F: Fma>(self, m: Self, a: Self) -> Self {
        if F::FUSED {
            Self([
                self.0[0].mul_add(m.0[0], a.0[0]),
                self.0[1].mul_add(m.0[1], a.0[1]),
                self.0[2].mul_add(m.0[2], a.0[2]),
                self.0[3].mul_add(m.0[3], a.0[3]),
            ])
        } else {
            self * m + a
        }
    }

    #[inline(always)]
    pub fn cmp_ge(self, o: Self) -> Mask4 {
        self.test(o, |a, b| a >= b)
    }

    #[inline(always)]
    pub fn is_finite(self) -> Mask4 {
        self.test(self, |a, _| a.is_finite())
    }

    /// Lane-wise 2ⁿ for integral `n` held as `n + ROUND` (see `gmr::exp_weights`): the low
    /// mantissa bits of such a value are n, so shifting them plus the exponent bias into
    /// the exponent field gives 2ⁿ.
    #[inline(always)]
    pub fn pow2_of_rounded(self) -> Self {
        self.map(|t| f64::from_bits(t.to_bits().wrapping_add(1023) << 52))
    }
}

impl From<[f64; 4]> for f64x4 {
    #[inline(always)]
    fn from(v: [f64; 4]) -> Self {
        Self(v)
    }
}

impl Mask4 {
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        ((self.0[0] | self.0[1]) | (self.0[2] | self.0[3])) != 0
    }

    /// Per lane: `t` where set, else `f`.
    #[inline(always)]
    pub fn blend(self, t: f64x4, f: f64x4) -> f64x4 {
        let pick = |l: usize| {
            let m = self.0[l];
            f64::from_bits((t.0[l].to_bits() & m) | (f.0[l].to_bits() & !m))
        };
        f64x4([pick(0), pick(1), pick(2), pick(3)])
    }
}

impl std::ops::BitAnd for Mask4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self([
            self.0[0] & o.0[0],
            self.0[1] & o.0[1],
            self.0[2] & o.0[2],
            self.0[3] & o.0[3],
        ])
    }
}

macro_rules! lane_op {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for f64x4 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl AddAssign for f64x4 {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// The instruction sets a hot kernel has a build for, in order: each later one can run the
/// earlier ones' code.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Isa {
    /// Baseline x86-64 (SSE2) or another architecture.
    Portable,
    /// AVX2 and FMA: 256-bit registers, fused multiply-add.
    Avx2Fma,
    /// AVX-512 (F and VL) beside AVX2 and FMA. The kernels keep their four-lane vectors; what
    /// the build gains is 32 vector registers instead of 16, so a rollout's eight goals in
    /// flight (two blocks, their K components' means, factors and weights) stay in registers
    /// where the AVX2 build spills them. The arithmetic is the AVX2+FMA build's, operation for
    /// operation, so the results are bit for bit the same (tested).
    Avx512,
}

thread_local! {
    /// Set by [`limit_isa`]: the best build this thread may run (for side-by-side benchmarks).
    static CEILING: Cell<Isa> = const { Cell::new(Isa::Avx512) };
}

/// Makes the calling thread run at most the `ceiling` build of the hot kernels (the default
/// is the best its processor supports). For benchmarks and tests that compare the builds in
/// one run.
pub fn limit_isa(ceiling: Isa) {
    CEILING.with(|c| c.set(ceiling));
}

/// The best build this processor supports (std caches the CPUID probe, so this is loads).
#[inline]
fn detected() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::is_x86_feature_detected as has;
        if !(has!("avx2") && has!("fma")) {
            Isa::Portable
        } else if has!("avx512f") && has!("avx512vl") {
            Isa::Avx512
        } else {
            Isa::Avx2Fma
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        Isa::Portable
    }
}

/// The build the hot kernels take on this thread.
#[inline]
pub fn isa() -> Isa {
    detected().min(CEILING.with(|c| c.get()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn min_max_follow_the_x86_nan_rule_and_fused_rounds_once() {
        let a = f64x4::from([1.0, f64::NAN, 3.0, -0.0]);
        let b = f64x4::from([2.0, 5.0, f64::NAN, 0.0]);
        assert_eq!(a.fast_min(b).as_array_ref()[..2], [1.0, 5.0]);
        assert!(a.fast_min(b).as_array_ref()[2].is_nan());
        assert_eq!(a.fast_max(b).as_array_ref()[..2], [2.0, 5.0]);
        // 0.1 · 10 − 1 is 0 rounded twice and 2⁻⁵⁴·5 rounded once.
        let x = f64x4::splat(0.1);
        let m = f64x4::splat(10.0);
        let c = f64x4::splat(-1.0);
        assert_eq!(x.mul_add::<Portable>(m, c).as_array_ref()[0], 0.0);
        assert_eq!(
            x.mul_add::<Fused>(m, c).as_array_ref()[0],
            0.1f64.mul_add(10.0, -1.0)
        );
        let t = f64x4::splat(6_755_399_441_055_744.0 + 3.0);
        assert_eq!(t.pow2_of_rounded().as_array_ref()[0], 8.0);
    }
}
