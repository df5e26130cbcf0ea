//! The maximum-entropy posterior P(G | ζ) ∝ P(G) e^{−β C_G} (paper eq. 9) and the
//! confidence c(G*) (eq. 10).
//!
//! With β = −ln ε / C_min the best goal's likelihood is ε and a goal with k times the
//! best cost gets ε^k: the posterior depends only on cost ratios, so it is the same in
//! millimetres and metres. When C_min = 0 (a perfect match) β is infinite: the goals with
//! zero cost share all the mass by their priors. A NaN cost counts as +∞ (that goal gets
//! nothing); when no cost is finite the posterior is the prior and nothing is predicted.

use super::{Posterior, MAX_GOALS};

/// Normalised priors for `n` goals: `priors` when it has exactly `n` positive finite values,
/// uniform otherwise. Callers validate configs first (`PredictorConfig::validate_for_goals`);
/// the fallback only keeps the hot path total.
pub fn normalised_priors(priors: Option<&[f64]>, n: usize, out: &mut [f64; MAX_GOALS]) {
    let n = n.min(MAX_GOALS);
    *out = [0.0; MAX_GOALS];
    let usable = priors
        .filter(|p| p.len() == n && p.iter().all(|v| v.is_finite() && *v > 0.0))
        .map(|p| p.iter().sum::<f64>())
        .filter(|s| s.is_finite() && *s > 0.0);
    match (priors, usable) {
        (Some(p), Some(sum)) => {
            for (o, v) in out.iter_mut().zip(p) {
                *o = v / sum;
            }
        }
        _ => {
            for o in out.iter_mut().take(n) {
                *o = 1.0 / n.max(1) as f64;
            }
        }
    }
}

/// Eq. 9 with β = −ln ε / C_min. `costs` are non-negative (negative values are clamped).
pub fn max_entropy(costs: &[f64], priors: &[f64], epsilon: f64, out: &mut Posterior) {
    let c_min = min_cost(costs);
    let beta = if c_min > 0.0 {
        -epsilon.ln() / c_min
    } else {
        f64::INFINITY
    };
    softmin(costs, priors, beta, out);
}

/// P(G) ∝ prior_G · e^{−β (C_G − C_min)} for a given β > 0 (β = ∞ keeps only the minimum).
/// Used directly by predictors whose costs are not positive (memory-based).
pub fn softmin(costs: &[f64], priors: &[f64], beta: f64, out: &mut Posterior) {
    let n = costs.len().min(MAX_GOALS).min(priors.len());
    out.count = n;
    out.probabilities = [0.0; MAX_GOALS];
    out.costs = [0.0; MAX_GOALS];
    for (o, c) in out.costs.iter_mut().zip(&costs[..n]) {
        *o = if c.is_nan() { f64::INFINITY } else { *c };
    }
    let c_min = out.costs[..n]
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    if n == 0 {
        out.best = None;
        out.confidence = 0.0;
        return;
    }
    if !c_min.is_finite() {
        out.probabilities[..n].copy_from_slice(&priors[..n]);
        normalise(&mut out.probabilities[..n]);
        out.best = None;
        out.confidence = 0.0;
        return;
    }
    let beta = if beta.is_nan() || beta <= 0.0 {
        0.0
    } else {
        beta
    };
    for (g, prior) in priors.iter().enumerate().take(n) {
        let excess = out.costs[g] - c_min;
        let like = if excess <= 0.0 {
            1.0
        } else if beta.is_infinite() || !excess.is_finite() {
            0.0
        } else {
            (-beta * excess).exp()
        };
        out.probabilities[g] = prior * like;
    }
    normalise(&mut out.probabilities[..n]);
    finish(out);
}

fn min_cost(costs: &[f64]) -> f64 {
    costs
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .map(|c| c.max(0.0))
        .fold(f64::INFINITY, f64::min)
}

fn normalise(p: &mut [f64]) {
    let sum: f64 = p.iter().sum();
    if sum.is_finite() && sum > 0.0 {
        for v in p.iter_mut() {
            *v /= sum;
        }
    } else {
        let u = 1.0 / p.len().max(1) as f64;
        p.iter_mut().for_each(|v| *v = u);
    }
}

/// Sets `best` (first index on ties) and the confidence of eq. 10 from the probabilities.
pub fn finish(out: &mut Posterior) {
    let n = out.count;
    let mut best = 0;
    for g in 1..n {
        if out.probabilities[g] > out.probabilities[best] {
            best = g;
        }
    }
    let runner_up = (0..n)
        .filter(|&g| g != best)
        .map(|g| out.probabilities[g])
        .fold(0.0, f64::max);
    out.best = (n > 0).then_some(best);
    out.confidence = if n > 0 {
        (out.probabilities[best] - runner_up).clamp(0.0, 1.0)
    } else {
        0.0
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn uniform(n: usize) -> [f64; MAX_GOALS] {
        let mut p = [0.0; MAX_GOALS];
        normalised_priors(None, n, &mut p);
        p
    }

    #[test]
    fn best_goal_gets_epsilon_ratio() {
        let mut out = Posterior::default();
        // Goal 1 has twice the best cost: its likelihood is ε² against ε for goal 0.
        max_entropy(&[1.0, 2.0], &uniform(2), 0.01, &mut out);
        let ratio = out.probabilities[1] / out.probabilities[0];
        assert!((ratio - 0.01).abs() < 1e-12, "{ratio}");
        assert_eq!(out.best, Some(0));
        assert!((out.confidence - (out.probabilities[0] - out.probabilities[1])).abs() < 1e-15);
        // Scale invariance: the same posterior in other units.
        let mut scaled = Posterior::default();
        max_entropy(&[1000.0, 2000.0], &uniform(2), 0.01, &mut scaled);
        assert!((scaled.probabilities[0] - out.probabilities[0]).abs() < 1e-12);
    }

    #[test]
    fn zero_minimum_shares_mass_among_zero_cost_goals() {
        let mut out = Posterior::default();
        max_entropy(&[0.0, 3.0, 0.0], &uniform(3), 0.01, &mut out);
        assert_eq!(&out.probabilities[..3], &[0.5, 0.0, 0.5]);
        assert_eq!(out.confidence, 0.0);
        max_entropy(&[0.0, 0.0], &uniform(2), 0.01, &mut out);
        assert_eq!(out.confidence, 0.0);
    }

    #[test]
    fn priors_and_nan() {
        let mut pri = [0.0; MAX_GOALS];
        normalised_priors(Some(&[3.0, 1.0]), 2, &mut pri);
        assert_eq!(&pri[..2], &[0.75, 0.25]);
        let mut out = Posterior::default();
        max_entropy(&[1.0, 1.0], &pri, 0.01, &mut out);
        assert_eq!(out.best, Some(0));
        assert!((out.probabilities[0] - 0.75).abs() < 1e-12);
        max_entropy(&[f64::NAN, 1.0], &uniform(2), 0.01, &mut out);
        assert_eq!(out.best, Some(1));
        assert_eq!(out.probabilities[0], 0.0);
        max_entropy(&[f64::NAN, f64::INFINITY], &uniform(2), 0.01, &mut out);
        assert_eq!(out.best, None);
        assert_eq!(&out.probabilities[..2], &[0.5, 0.5]);
        // Wrong-length priors fall back to uniform.
        normalised_priors(Some(&[1.0, 2.0, 3.0]), 2, &mut pri);
        assert_eq!(&pri[..2], &[0.5, 0.5]);
    }
}
