//! The log density of a von Mises–Fisher distribution of directions, ln C_d(κ) + κ cos θ,
//! in the model's dimension d (2: the von Mises density on the circle; 3: the sphere).
//!
//! Why the normalising constant: the likelihood predictor's mixture weighs two direction
//! densities of different concentration against each other (`likelihood.rs`); without
//! C_d(κ) a sharper density would be penalised for its sharpness instead of rewarded where
//! the direction agrees. Computed once per predictor, never per step.

/// ln C_d(κ): the log normalising constant of the vMF density on the unit sphere of ℝ^d,
/// for d = 2 (1 / (2π I₀(κ))) or 3 (κ / (4π sinh κ)); other dimensions are treated as 3,
/// the largest the models have. `kappa` must be finite and ≥ 0.
pub(crate) fn log_normaliser(dim: usize, kappa: f64) -> f64 {
    use std::f64::consts::PI;
    if dim == 2 {
        return -(2.0 * PI).ln() - ln_bessel_i0(kappa);
    }
    if kappa < 1e-8 {
        // κ / sinh κ → 1: the uniform density on the sphere.
        return -(4.0 * PI).ln();
    }
    // ln sinh κ = κ + ln(1 − e^{−2κ}) − ln 2, without overflow for large κ.
    let ln_sinh = kappa + (-(-2.0 * kappa).exp()).ln_1p() - std::f64::consts::LN_2;
    kappa.ln() - (4.0 * PI).ln() - ln_sinh
}

/// The concentration κ of a vMF density about a known mean direction whose samples have
/// mean cosine `mean_cos` to it: the approximation of Banerjee et al. (JMLR 2005) to the
/// maximum-likelihood equation A_d(κ) = mean cos, κ ≈ r̄ (d − r̄²) / (1 − r̄²), within 7 %
/// of the exact root in 2 and 3 dimensions for κ from 1 to 64 (unit-tested). 0 when the directions are no
/// better than chance (r̄ ≤ 0); at most `MAX_FITTED` (r̄ → 1, a perfect fit).
pub(crate) fn concentration_from_mean_cos(dim: usize, mean_cos: f64) -> f64 {
    const MAX_FITTED: f64 = 1e4;
    if mean_cos.is_nan() || mean_cos <= 0.0 {
        return 0.0;
    }
    let r = mean_cos.min(1.0);
    let d = if dim == 2 { 2.0 } else { 3.0 };
    let denom = 1.0 - r * r;
    if denom <= 0.0 {
        return MAX_FITTED;
    }
    (r * (d - r * r) / denom).min(MAX_FITTED)
}

/// ln I₀(κ), the modified Bessel function of the first kind and order 0: its power series
/// Σ (κ/2)^{2m} / (m!)² summed scaled by e^{−κ} up to κ = 50, beyond that the asymptotic
/// expansion e^κ / √(2πκ) · (1 + 1/(8κ) + 9/(128κ²) + 225/(3072κ³) + 11025/(98304κ⁴)),
/// whose next term is below 1e-9 there.
fn ln_bessel_i0(kappa: f64) -> f64 {
    if kappa > 50.0 {
        let k = kappa;
        let series = 1.0
            + 1.0 / (8.0 * k)
            + 9.0 / (128.0 * k.powi(2))
            + 225.0 / (3072.0 * k.powi(3))
            + 11025.0 / (98304.0 * k.powi(4));
        return k - 0.5 * (2.0 * std::f64::consts::PI * k).ln() + series.ln();
    }
    if kappa == 0.0 {
        return 0.0;
    }
    let half = (0.5 * kappa).ln();
    let mut ln_fact = 0.0;
    let mut sum = 0.0;
    for m in 0..400u32 {
        if m > 0 {
            ln_fact += f64::from(m).ln();
        }
        let term = (2.0 * f64::from(m) * half - 2.0 * ln_fact - kappa).exp();
        sum += term;
        if f64::from(m) > kappa && term < 1e-17 * sum {
            break;
        }
    }
    kappa + sum.ln()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The density integrates to one over the circle and the sphere, for broad and sharp
    /// concentrations (midpoint rule in θ; on the sphere the area element is 2π sin θ dθ).
    #[test]
    fn the_densities_integrate_to_one() {
        for kappa in [0.0, 0.5, 4.0, 16.0, 49.0, 51.0, 200.0] {
            let n = 200_000;
            let h = PI / n as f64;
            let (mut circle, mut sphere) = (0.0, 0.0);
            let (c2, c3) = (log_normaliser(2, kappa), log_normaliser(3, kappa));
            for i in 0..n {
                let t = (i as f64 + 0.5) * h;
                circle += 2.0 * (c2 + kappa * t.cos()).exp() * h;
                sphere += 2.0 * PI * t.sin() * (c3 + kappa * t.cos()).exp() * h;
            }
            assert!((circle - 1.0).abs() < 1e-6, "κ = {kappa}: circle {circle}");
            assert!((sphere - 1.0).abs() < 1e-6, "κ = {kappa}: sphere {sphere}");
        }
    }

    /// The estimate recovers the concentration whose mean cosine it is given: A₂(κ) =
    /// I₁(κ)/I₀(κ) and A₃(κ) = coth κ − 1/κ, computed here by quadrature / closed form.
    #[test]
    fn the_fitted_concentration_inverts_the_mean_cosine() {
        for kappa in [1.0, 4.0, 16.0, 64.0] {
            let n = 100_000;
            let h = PI / n as f64;
            let c2 = log_normaliser(2, kappa);
            let mean_cos_2: f64 = (0..n)
                .map(|i| {
                    let t = (i as f64 + 0.5) * h;
                    2.0 * t.cos() * (c2 + kappa * t.cos()).exp() * h
                })
                .sum();
            let mean_cos_3 = 1.0 / kappa.tanh() - 1.0 / kappa;
            for (d, r) in [(2, mean_cos_2), (3, mean_cos_3)] {
                let k = concentration_from_mean_cos(d, r);
                assert!((k / kappa - 1.0).abs() < 0.07, "d {d}, κ {kappa}: {k}");
            }
        }
        assert_eq!(concentration_from_mean_cos(2, -0.1), 0.0);
        assert_eq!(concentration_from_mean_cos(3, f64::NAN), 0.0);
        assert_eq!(concentration_from_mean_cos(3, 1.0), 1e4);
    }

    #[test]
    fn bessel_matches_known_values() {
        // I₀(1) = 1.2660658777520082, I₀(10) = 2815.716628466254.
        assert!((ln_bessel_i0(1.0) - 1.266_065_877_752_008_f64.ln()).abs() < 1e-14);
        assert!((ln_bessel_i0(10.0) - 2_815.716_628_466_254_f64.ln()).abs() < 1e-13);
        // The series and the expansion agree where they meet.
        let below = ln_bessel_i0(50.0);
        let above = ln_bessel_i0(50.0 + 1e-9);
        assert!((below - above).abs() < 1e-8, "{below} vs {above}");
        assert!(ln_bessel_i0(1e6).is_finite());
    }
}
