//! The hindsight-optimisation peer (Javdani, Srinivasa & Bagnell, "Shared autonomy via
//! hindsight optimization", RSS 2015), written from the published method.
//!
//! Javdani's policy does not commit to one goal: it picks the robot action that minimises
//! the expected cost-to-go under the goal posterior, E_{G∼P(G|ξ)}[Q_G(x, a)] ("hindsight":
//! each goal is assumed known once the expectation is taken). With a cost-to-go that is,
//! near each goal's optimal action a*_G, quadratic in the action, the minimiser is the
//! posterior-weighted mean Σ_G P(G|ξ) a*_G: the robot moves in the direction all the likely
//! goals share while they are still ambiguous, and towards one goal as it becomes certain.
//! Here a*_G is the same planner the blend uses, f̂(ξ − G) bounded by the speed limit (the
//! user's preferred way to G rather than a straight line), so the two peers differ only in
//! how they arbitrate. Javdani's assistance is always on (no confidence threshold); it is
//! combined with the user's command with a constant weight, the largest α the blend ever
//! uses, so that both peers have the same authority budget.
//!
//! The posterior is an input: Javdani's own (the max-entropy IOC posterior over the path so
//! far, i.e. the memory-based predictor) or SDD's/SPD's.

use glam::DVec3;

use crate::assist::{clamp_speed, plan, AssistConfig, Blend};
use crate::behavior::Gmr;
use crate::intent::Posterior;

/// Σ_G P(G|ξ) a*_G with a*_G = plan(ξ, G); zero when the posterior is empty.
#[inline]
pub fn expected_action(
    gmr: &Gmr,
    position: DVec3,
    goals: &[DVec3],
    posterior: &Posterior,
    cfg: &AssistConfig,
) -> DVec3 {
    let n = posterior.count.min(goals.len());
    let mut a = DVec3::ZERO;
    for (g, goal) in goals.iter().enumerate().take(n) {
        let p = posterior.probabilities[g];
        if p > 0.0 && p.is_finite() {
            let v = plan(gmr, position, *goal, cfg);
            if v.is_finite() {
                a += v * p;
            }
        }
    }
    clamp_speed(a, cfg.speed_limit)
}

/// u* = (1 − γ) u + γ a with γ = `weight` (Javdani's always-on assistance); finite and
/// within the speed limit.
#[inline]
pub fn hindsight_blend(cfg: &AssistConfig, user: DVec3, action: DVec3, weight: f64) -> Blend {
    let user = clamp_speed(user, cfg.speed_limit);
    let w = if action.is_finite() && weight.is_finite() {
        weight.clamp(0.0, 1.0)
    } else {
        0.0
    };
    Blend {
        velocity: clamp_speed((1.0 - w) * user + w * action, cfg.speed_limit),
        alpha: w,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intent::MAX_GOALS;
    use crate::test_models::straight;

    fn posterior(p: &[f64]) -> Posterior {
        let mut out = Posterior {
            count: p.len(),
            ..Posterior::default()
        };
        out.probabilities[..p.len()].copy_from_slice(p);
        out
    }

    #[test]
    fn uncertain_posterior_moves_along_the_shared_direction() {
        let gmr = straight();
        let cfg = AssistConfig::default();
        let goals = [DVec3::new(0.2, 0.0, 0.0), DVec3::new(-0.2, 0.0, 0.0)];
        let x = DVec3::new(0.0, -0.4, 0.0);
        // 50/50: the sideways parts cancel, the robot moves straight up between the goals.
        let a = expected_action(&gmr, x, &goals, &posterior(&[0.5, 0.5]), &cfg);
        assert!(a.x.abs() < 1e-12 && a.y > 0.0, "{a}");
        // Certain: exactly the planner towards that goal.
        let a = expected_action(&gmr, x, &goals, &posterior(&[1.0, 0.0]), &cfg);
        assert!((a - plan(&gmr, x, goals[0], &cfg)).length() < 1e-12);
        // Empty posterior: no action.
        let a = expected_action(&gmr, x, &goals, &Posterior::default(), &cfg);
        assert_eq!(a, DVec3::ZERO);
        assert_eq!(MAX_GOALS, Posterior::default().probabilities.len());
    }

    #[test]
    fn blend_is_always_on_and_bounded() {
        let cfg = AssistConfig::default();
        let b = hindsight_blend(&cfg, DVec3::X * 0.2, DVec3::Y * 0.2, 0.5);
        assert!((b.velocity - DVec3::new(0.1, 0.1, 0.0)).length() < 1e-12);
        assert_eq!(b.alpha, 0.5);
        let b = hindsight_blend(&cfg, DVec3::X * 10.0, DVec3::splat(f64::NAN), 0.5);
        assert_eq!(b.alpha, 0.0);
        assert!(b.velocity.length() <= cfg.speed_limit);
    }
}
