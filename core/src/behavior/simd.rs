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
//! ([`Isa::Avx512`]); [`isa`] selects one per call from the processor's features (std
//! caches the CPUID probe, so the check is a few loads). Under AVX-512 the SPD rollouts run
//! on [`f64x8`], eight goals per register and two such blocks in flight, through the same
//! kernel written over [`Vector`]; the DTW kernels keep four lanes (BENCHMARKS.md,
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
        impl $trait for f64x8 {
            type Output = Self;
            #[inline(always)]
            fn $method(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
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

impl AddAssign for f64x8 {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

/// Eight f64 lanes, one AVX-512 register: the rollouts' vector in the [`Isa::Avx512`] build,
/// where the processor's 512-bit units do eight goals' arithmetic per instruction. Every
/// operation is the scalar one per lane, as in [`f64x4`], so a lane computes bit for bit
/// what the four-lane fused build computes for it.
#[allow(non_camel_case_types)]
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[repr(C, align(64))]
pub struct f64x8([f64; 8]);

/// [`Mask4`] for [`f64x8`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask8([u64; 8]);

impl f64x8 {
    #[inline(always)]
    fn map(self, f: impl Fn(f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l])))
    }

    #[inline(always)]
    fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self(std::array::from_fn(|l| f(self.0[l], o.0[l])))
    }

    #[inline(always)]
    fn test(self, o: Self, f: impl Fn(f64, f64) -> bool) -> Mask8 {
        Mask8(std::array::from_fn(|l| {
            (f(self.0[l], o.0[l]) as u64).wrapping_neg()
        }))
    }

    /// Two four-lane vectors side by side (`lo` in lanes 0–3).
    #[inline(always)]
    pub fn join(lo: f64x4, hi: f64x4) -> Self {
        let (a, b) = (lo.0, hi.0);
        Self([a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]])
    }

    /// The inverse of [`f64x8::join`].
    #[inline(always)]
    pub fn split(self) -> [f64x4; 2] {
        let a = self.0;
        [
            f64x4([a[0], a[1], a[2], a[3]]),
            f64x4([a[4], a[5], a[6], a[7]]),
        ]
    }

    #[inline(always)]
    pub fn as_array_ref(&self) -> &[f64; 8] {
        &self.0
    }

    #[inline(always)]
    pub fn as_array_mut(&mut self) -> &mut [f64; 8] {
        &mut self.0
    }
}

impl Mask8 {
    /// Whether any lane is set.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.iter().fold(0, |a, m| a | m) != 0
    }
}

/// The vector arithmetic the hot kernels are written in, so one kernel serves [`f64x4`] (the
/// portable, AVX2+FMA and four-lane AVX-512 builds) and [`f64x8`] (the eight-lane AVX-512
/// rollouts). Each method is the inherent one of the same name.
pub trait Vector:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> + AddAssign
{
    /// The lane-wise comparison result.
    type Mask: Copy + std::ops::BitAnd<Output = Self::Mask>;
    const ZERO: Self;
    const ONE: Self;
    /// Lanes, a multiple of four: the vector is `WIDTH / 4` [`f64x4`] quarters.
    const WIDTH: usize;
    fn splat(v: f64) -> Self;
    fn lanes(&self) -> &[f64];
    fn lanes_mut(&mut self) -> &mut [f64];
    /// Lanes `4i..4i + 4` as a four-lane vector.
    fn quarter(self, i: usize) -> f64x4;
    /// The vector whose quarter `i` is `q(i)` (the inverse of [`Vector::quarter`]).
    fn from_quarters(q: impl Fn(usize) -> f64x4) -> Self;
    /// A coefficient stored as a four-lane splat (as [`crate::behavior::gmr`] keeps them),
    /// in this width.
    fn widen_splat(q: f64x4) -> Self;
    fn mul_add<F: Fma>(self, m: Self, a: Self) -> Self;
    fn fast_max(self, o: Self) -> Self;
    fn cmp_ge(self, o: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    fn pow2_of_rounded(self) -> Self;
    fn any(m: Self::Mask) -> bool;
    /// Per lane: `t` where `m` is set, else `f`.
    fn blend(m: Self::Mask, t: Self, f: Self) -> Self;
}

impl Vector for f64x4 {
    type Mask = Mask4;
    const ZERO: Self = f64x4::ZERO;
    const ONE: Self = f64x4::ONE;
    const WIDTH: usize = 4;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        f64x4::splat(v)
    }
    #[inline(always)]
    fn lanes(&self) -> &[f64] {
        &self.0
    }
    #[inline(always)]
    fn lanes_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }
    #[inline(always)]
    fn quarter(self, _: usize) -> f64x4 {
        self
    }
    #[inline(always)]
    fn from_quarters(q: impl Fn(usize) -> f64x4) -> Self {
        q(0)
    }
    #[inline(always)]
    fn widen_splat(q: f64x4) -> Self {
        q
    }
    #[inline(always)]
    fn mul_add<F: Fma>(self, m: Self, a: Self) -> Self {
        f64x4::mul_add::<F>(self, m, a)
    }
    #[inline(always)]
    fn fast_max(self, o: Self) -> Self {
        f64x4::fast_max(self, o)
    }
    #[inline(always)]
    fn cmp_ge(self, o: Self) -> Mask4 {
        f64x4::cmp_ge(self, o)
    }
    #[inline(always)]
    fn is_finite(self) -> Mask4 {
        f64x4::is_finite(self)
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        f64x4::pow2_of_rounded(self)
    }
    #[inline(always)]
    fn any(m: Mask4) -> bool {
        m.any()
    }
    #[inline(always)]
    fn blend(m: Mask4, t: Self, f: Self) -> Self {
        m.blend(t, f)
    }
}

impl Vector for f64x8 {
    type Mask = Mask8;
    const ZERO: Self = Self([0.0; 8]);
    const ONE: Self = Self([1.0; 8]);
    const WIDTH: usize = 8;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        Self([v; 8])
    }
    #[inline(always)]
    fn lanes(&self) -> &[f64] {
        &self.0
    }
    #[inline(always)]
    fn lanes_mut(&mut self) -> &mut [f64] {
        &mut self.0
    }
    #[inline(always)]
    fn quarter(self, i: usize) -> f64x4 {
        self.split()[i]
    }
    #[inline(always)]
    fn from_quarters(q: impl Fn(usize) -> f64x4) -> Self {
        Self::join(q(0), q(1))
    }
    #[inline(always)]
    fn widen_splat(q: f64x4) -> Self {
        Self([q.0[0]; 8])
    }
    #[inline(always)]
    fn mul_add<F: Fma>(self, m: Self, a: Self) -> Self {
        if F::FUSED {
            Self(std::array::from_fn(|l| self.0[l].mul_add(m.0[l], a.0[l])))
        } else {
            self * m + a
        }
    }
    #[inline(always)]
    fn fast_max(self, o: Self) -> Self {
        self.zip(o, |a, b| if a > b { a } else { b })
    }
    #[inline(always)]
    fn cmp_ge(self, o: Self) -> Mask8 {
        self.test(o, |a, b| a >= b)
    }
    #[inline(always)]
    fn is_finite(self) -> Mask8 {
        self.test(self, |a, _| a.is_finite())
    }
    #[inline(always)]
    fn pow2_of_rounded(self) -> Self {
        self.map(|t| f64::from_bits(t.to_bits().wrapping_add(1023) << 52))
    }
    #[inline(always)]
    fn any(m: Mask8) -> bool {
        m.any()
    }
    #[inline(always)]
    fn blend(m: Mask8, t: Self, f: Self) -> Self {
        Self(std::array::from_fn(|l| {
            let k = m.0[l];
            f64::from_bits((t.0[l].to_bits() & k) | (f.0[l].to_bits() & !k))
        }))
    }
}

impl std::ops::BitAnd for Mask8 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(std::array::from_fn(|l| self.0[l] & o.0[l]))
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
    /// AVX-512 (F and VL) beside AVX2 and FMA: 32 registers of 512 bits. The SPD rollouts
    /// take [`f64x8`] here, sixteen goals in flight (two blocks of eight: their states, the
    /// K components' log-weights, the accumulators, which fit in 32 registers); the other
    /// kernels keep the AVX2+FMA build's four lanes with twice its registers. Either way a
    /// lane's arithmetic is the AVX2+FMA build's, operation for operation, so the results are
    /// bit for bit the same (tested).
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
