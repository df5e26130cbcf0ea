//! e^x for the GMR weights, written so that a loop over lanes compiles to vector
//! instructions (the C library's `exp` is a call per value and stops vectorisation).
//!
//! GMR only needs e^x for x = ln h_k − max_k ln h_k ∈ [−40, 0] (smaller weights are cut),
//! so there is no overflow, underflow or special-case handling beyond NaN passing through.
//! Cody–Waite reduction x = n ln 2 + r with |r| ≤ ½ ln 2 (ln 2 split so that n·ln2_hi is
//! exact), then the Taylor polynomial of e^r to degree 12, whose truncation error
//! |r|¹³/13! < 1.7e-16 is below one ulp; the result is within a few ulp of the correctly
//! rounded value (tested below against `f64::exp`), far inside the 1e-9 agreement the
//! numpy reference test asserts.

/// 1.5 · 2⁵²: adding it rounds to an integer held in the low mantissa bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// ln 2 split (fdlibm): the high part has 32 significant bits, so n · LN2_HI is exact.
const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
/// 1/k! for k = 12 down to 2 (Horner order).
const INV_FACT: [f64; 11] = [
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    1.0 / 2.0,
];

/// Lowest argument [`exp_weight`] is exact for; below it the caller cuts the weight to 0.
pub const EXP_WEIGHT_MIN: f64 = -40.0;

/// e^x for x ∈ [[`EXP_WEIGHT_MIN`], 0] (NaN gives NaN). Branch-free and inlined, so a loop
/// over lanes vectorises.
#[inline(always)]
pub fn exp_weight(x: f64) -> f64 {
    let t = x * std::f64::consts::LOG2_E + ROUND;
    let n = t - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = INV_FACT[0];
    for c in &INV_FACT[1..] {
        p = p * r + c;
    }
    p = p * r + 1.0;
    p = p * r + 1.0;
    // n as an integer: t's bits exceed ROUND's by exactly n while |n| < 2⁵¹.
    let k = (t.to_bits() as i64).wrapping_sub(ROUND.to_bits() as i64);
    let scale = f64::from_bits((k.wrapping_add(1023) as u64) << 52);
    p * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn within_a_few_ulp_of_the_library_exp_on_the_whole_range() {
        let steps = 400_000;
        let mut worst = 0.0f64;
        for i in 0..=steps {
            let x = EXP_WEIGHT_MIN * i as f64 / steps as f64;
            let (fast, lib) = (exp_weight(x), x.exp());
            worst = worst.max(((fast - lib) / lib).abs());
        }
        // Both have errors below 1 ulp of their own; 4 ulp (≈ 8.9e-16) bounds the difference.
        assert!(
            worst <= 4.0 * f64::EPSILON,
            "worst relative error {worst:e}"
        );
        assert_eq!(exp_weight(0.0), 1.0);
        assert!(exp_weight(f64::NAN).is_nan());
    }
}
