//! Cartesian velocity → joint velocity: damped least squares on the full twist (the linear
//! velocity commanded, an angular velocity that holds the start orientation), with damping
//! that grows near singularities (Nakamura's manipulability rule) and a null-space motion
//! away from the joint limits.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use super::kinematics::{Chain, JOINTS};
use super::limits::JointLimits;

/// How the servo resolves a Cartesian command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoConfig {
    /// The largest damping λ, applied at manipulability zero.
    pub max_damping: f64,
    /// Below this manipulability √det(J Jᵀ) damping starts.
    pub manipulability_threshold: f64,
    /// Orientation error → angular velocity, 1/s.
    pub orientation_gain: f64,
    /// At most this angular velocity to restore the orientation, rad/s.
    pub max_angular_speed: f64,
    /// Null-space gain of the joint-limit avoidance, 1/s.
    pub null_space_gain: f64,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            max_damping: 0.08,
            manipulability_threshold: 0.03,
            orientation_gain: 4.0,
            max_angular_speed: 1.0,
            null_space_gain: 0.5,
        }
    }
}

/// What the servo saw in one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoStep {
    pub joint_velocity: [f64; JOINTS],
    /// √det(J Jᵀ): zero at a singularity.
    pub manipulability: f64,
    /// Damping was applied (near a singularity).
    pub damped: bool,
    /// The joint velocity was scaled down to the velocity limits.
    pub velocity_scaled: bool,
}

impl ServoStep {
    /// No usable solution (the factorisation failed or the solution is not finite): the
    /// joints are told to stand still, flagged as damped.
    fn hold(manipulability: f64) -> Self {
        ServoStep {
            joint_velocity: [0.0; JOINTS],
            manipulability,
            damped: true,
            velocity_scaled: false,
        }
    }
}

/// The joint velocity that follows `linear` (m/s, base frame) and turns the hand back to
/// `hold`, plus a null-space motion towards the middle of the joint ranges, scaled as a
/// whole to the joint velocity limits (so the direction is kept).
pub fn resolve(
    chain: &Chain,
    limits: &JointLimits,
    cfg: &ServoConfig,
    q: &[f64; JOINTS],
    linear: Vector3<f64>,
    hold: &Matrix3<f64>,
) -> ServoStep {
    let (pose, j) = chain.jacobian(q);
    // sin θ · axis of the rotation from the hand to `hold`: the vee of its skew part, well
    // defined at θ = 0 (an acos of the trace is NaN once rounding pushes it past 3).
    let r = hold * pose.rotation.transpose();
    let error = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let mut angular = error * cfg.orientation_gain;
    if angular.norm() > cfg.max_angular_speed {
        angular *= cfg.max_angular_speed / angular.norm();
    }
    let twist = SVector::<f64, 6>::new(
        linear.x, linear.y, linear.z, angular.x, angular.y, angular.z,
    );
    let jjt: SMatrix<f64, 6, 6> = j * j.transpose();
    let manipulability = jjt.determinant().max(0.0).sqrt();
    let w0 = cfg.manipulability_threshold;
    let lambda2 = if manipulability < w0 {
        cfg.max_damping.powi(2) * (1.0 - (manipulability / w0).powi(2))
    } else {
        0.0
    };
    // λ is at least a hair above zero so the factorisation never fails at a singularity.
    let a = jjt + SMatrix::<f64, 6, 6>::identity() * lambda2.max(1e-10);
    let Some(chol) = a.cholesky() else {
        return ServoStep::hold(manipulability);
    };
    let mut qd: SVector<f64, JOINTS> = j.transpose() * chol.solve(&twist);
    // Null space: away from the limits, projected so it does not move the hand.
    let mut qd0 = SVector::<f64, JOINTS>::zeros();
    for i in 0..JOINTS {
        let mid = 0.5 * (limits.lower[i] + limits.upper[i]);
        let range = limits.upper[i] - limits.lower[i];
        qd0[i] = -cfg.null_space_gain * 2.0 * (q[i] - mid) / range;
    }
    qd += qd0 - j.transpose() * chol.solve(&(j * qd0));
    if qd.iter().any(|x| !x.is_finite()) {
        return ServoStep::hold(manipulability);
    }
    let mut scale: f64 = 1.0;
    for i in 0..JOINTS {
        if qd[i].abs() > limits.velocity[i] {
            scale = scale.min(limits.velocity[i] / qd[i].abs());
        }
    }
    let mut joint_velocity = [0.0; JOINTS];
    for i in 0..JOINTS {
        joint_velocity[i] = qd[i] * scale;
    }
    ServoStep {
        joint_velocity,
        manipulability,
        damped: lambda2 > 0.0,
        velocity_scaled: scale < 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::panda::PANDA;

    #[test]
    fn a_well_conditioned_command_is_followed_with_the_orientation_held() {
        let q = PANDA.home;
        let pose = PANDA.chain.forward(&q);
        let v = Vector3::new(0.1, -0.05, 0.02);
        let s = resolve(
            &PANDA.chain,
            &PANDA.limits,
            &ServoConfig::default(),
            &q,
            v,
            &pose.rotation,
        );
        assert!(!s.damped && !s.velocity_scaled);
        let (_, j) = PANDA.chain.jacobian(&q);
        let qd = SVector::<f64, JOINTS>::from_column_slice(&s.joint_velocity);
        let twist = j * qd;
        for k in 0..3 {
            assert!((twist[k] - v[k]).abs() < 1e-9, "linear {k}: {}", twist[k]);
            assert!(twist[k + 3].abs() < 1e-9, "angular {k}: {}", twist[k + 3]);
        }
    }

    #[test]
    fn at_a_singularity_the_joint_velocity_stays_bounded() {
        // Stretched straight up: the wrist is singular.
        let q = [0.0, 0.0, 0.0, -0.0698, 0.0, 0.0, 0.0];
        let pose = PANDA.chain.forward(&q);
        let v = Vector3::new(0.0, 0.0, 0.25);
        let s = resolve(
            &PANDA.chain,
            &PANDA.limits,
            &ServoConfig::default(),
            &q,
            v,
            &pose.rotation,
        );
        assert!(s.damped);
        for (i, qd) in s.joint_velocity.iter().enumerate() {
            assert!(qd.is_finite() && qd.abs() <= PANDA.limits.velocity[i] + 1e-12);
        }
    }
}
