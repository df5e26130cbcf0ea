//! The planner p_T = f̂(ξ_T − P_G*) (eq. 11) and the blend u* = (1 − α)u_T + α p_T (eq. 12).

use glam::DVec3;

use super::config::AssistConfig;
use super::obstacles::Obstacles;
use crate::behavior::Gmr;

/// Relative margin below the limit a clamped velocity is scaled to: `v * (limit / |v|)`
/// alone can come out an ulp above the limit, and the limit is a promise to the arm.
const CLAMP_MARGIN: f64 = 1e-12;

/// Clamps a velocity so that `|result| <= limit` holds as computed (`DVec3::length`);
/// non-finite input (or limit) becomes zero, the only safe answer. A velocity whose length
/// overflows keeps its direction.
#[inline]
pub fn clamp_speed(v: DVec3, limit: f64) -> DVec3 {
    if !(v.is_finite() && limit.is_finite() && limit >= 0.0) {
        return DVec3::ZERO;
    }
    let speed = v.length();
    if speed <= limit {
        return v;
    }
    // Normalise by the largest component first so that |u| cannot overflow.
    let u = v / v.abs().max_element();
    u * (limit * (1.0 - CLAMP_MARGIN) / u.length())
}

/// The user-preferred motion towards the predicted goal, bounded by the speed limit.
#[inline]
pub fn plan(gmr: &Gmr, position: DVec3, goal: DVec3, cfg: &AssistConfig) -> DVec3 {
    clamp_speed(gmr.velocity_towards(position, goal), cfg.speed_limit)
}

/// [`plan`] modulated round `obstacles` ([`Obstacles::modulate`]), within the speed limit
/// again (the modulation speeds the tangent up). The one planner of the pipeline's `infer`
/// and of the study's trials, so both go round an obstacle alike; without obstacles it is
/// [`plan`] exactly.
#[inline]
pub fn plan_around(
    gmr: &Gmr,
    position: DVec3,
    goal: DVec3,
    cfg: &AssistConfig,
    obstacles: &Obstacles,
) -> DVec3 {
    let p = plan(gmr, position, goal, cfg);
    if obstacles.is_empty() {
        return p;
    }
    clamp_speed(obstacles.modulate(position, p), cfg.speed_limit)
}

/// The command sent to the robot and how much autonomy it holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blend {
    /// u*, with |u*| ≤ the speed limit.
    pub velocity: DVec3,
    pub alpha: f64,
}

/// Blends the user's command with the plan according to the confidence. A non-finite plan
/// or confidence falls back to the user's own command (α = 0); the result is always finite
/// and within the speed limit.
#[inline]
pub fn blend(cfg: &AssistConfig, user: DVec3, planned: DVec3, confidence: f64) -> Blend {
    let user = clamp_speed(user, cfg.speed_limit);
    let alpha = if planned.is_finite() {
        cfg.alpha(confidence)
    } else {
        0.0
    };
    let mixed = if alpha > 0.0 {
        (1.0 - alpha) * user + alpha * planned
    } else {
        user
    };
    Blend {
        velocity: clamp_speed(mixed, cfg.speed_limit),
        alpha,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> AssistConfig {
        AssistConfig {
            sigma_min: 0.2,
            sigma_max: 0.6,
            alpha_max: 0.8,
            speed_limit: 1.0,
            ..AssistConfig::default()
        }
    }

    #[test]
    fn alpha_is_piecewise_linear() {
        let c = cfg();
        assert_eq!(c.alpha(0.1), 0.0);
        assert_eq!(c.alpha(0.2), 0.0);
        assert!((c.alpha(0.4) - 0.4).abs() < 1e-12);
        assert_eq!(c.alpha(0.6), 0.8);
        assert_eq!(c.alpha(1.0), 0.8);
        assert_eq!(c.alpha(f64::NAN), 0.0);
    }

    #[test]
    fn blend_mixes_and_limits() {
        let c = cfg();
        let b = blend(&c, DVec3::X * 0.5, DVec3::Y * 0.5, 1.0);
        assert!((b.velocity - DVec3::new(0.1, 0.4, 0.0)).length() < 1e-12);
        let fast = blend(&c, DVec3::X * 10.0, DVec3::ZERO, 0.0);
        assert!((fast.velocity.length() - 1.0).abs() < 1e-12);
        let bad = blend(&c, DVec3::X * 0.3, DVec3::splat(f64::NAN), 1.0);
        assert_eq!(bad.alpha, 0.0);
        assert_eq!(bad.velocity, DVec3::X * 0.3);
        let nan_user = blend(&c, DVec3::splat(f64::INFINITY), DVec3::Y * 0.5, 0.0);
        assert_eq!(nan_user.velocity, DVec3::ZERO);
    }

    /// Found by tests/integration/reliability_props.rs: scaling by limit / |v| gave |u*| one ulp above
    /// a 1e-6 limit.
    #[test]
    fn clamped_speed_never_exceeds_the_limit_by_rounding() {
        let v = DVec3::new(0.0, 0.5211971069061013, -1.8390133848210393);
        assert!(clamp_speed(v, 1e-6).length() <= 1e-6);
        let v = DVec3::new(9.11527448215865e-1, 4.112392383383104e-1, 0.0);
        assert!(clamp_speed(v, 1e-6).length() <= 1e-6);
        // Lengths that overflow keep their direction instead of collapsing to zero.
        let huge = clamp_speed(DVec3::new(1e300, -1e300, 0.0), 2.0);
        assert!(huge.length() <= 2.0 && huge.length() > 1.99);
        assert!(huge.x > 0.0 && huge.y < 0.0);
        assert_eq!(clamp_speed(DVec3::X, f64::NAN), DVec3::ZERO);
    }

    #[test]
    fn config_validation_names_the_field() {
        let mut c = cfg();
        c.alpha_max = 1.5;
        assert_eq!(c.validate().map_err(|e| e.field), Err("alpha_max"));
        let mut c = cfg();
        c.sigma_min = 0.7;
        assert_eq!(c.validate().map_err(|e| e.field), Err("sigma_min"));
        let mut c = cfg();
        c.speed_limit = -1.0;
        assert_eq!(c.validate().map_err(|e| e.field), Err("speed_limit"));
        let mut c = cfg();
        c.angle_off = c.angle_on;
        assert_eq!(c.validate().map_err(|e| e.field), Err("angle_off"));
        let mut c = cfg();
        c.agreement_length_m = 0.0;
        assert_eq!(c.validate().map_err(|e| e.field), Err("agreement_length_m"));
        assert!(cfg().validate().is_ok());
    }
}
