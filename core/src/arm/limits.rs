//! Joint limits and the one motion law every joint command goes through: velocity tracking
//! within the velocity, acceleration and jerk limits, with a guard that keeps each joint
//! able to stop before its position limit. A safe stop is the same law with targets ramped
//! to zero (all joints on one ramp: `SimulatedArm::stop`), so a stop is one the arm can
//! execute (a controlled stop, IEC 60204-1 category 1), not a jump to zero velocity. The
//! guard below assumes the quickest stop (target zero at once), which is never further than
//! the ramp's: a joint on the ramp is braked by the guard as soon as it would need more.
//!
//! Why the guard simulates the stop instead of using a closed-form braking distance: the
//! stop the guard assumes must be exactly the stop the arm will later execute, step by
//! step, or rounding can carry a joint past its limit. With the exact discrete profile the
//! argument is an induction: the state held is always one whose stop stays inside the
//! limits, because either the new candidate's stop does, or the arm takes the first step of
//! the stop it already had.

use super::kinematics::JOINTS;

/// Per-joint limits, SI units (rad, rad/s, rad/s², rad/s³).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower: [f64; JOINTS],
    pub upper: [f64; JOINTS],
    pub velocity: [f64; JOINTS],
    pub acceleration: [f64; JOINTS],
    pub jerk: [f64; JOINTS],
}

/// One joint's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub acceleration: f64,
    pub jerk: f64,
}

impl JointLimits {
    pub fn axis(&self, i: usize) -> AxisLimits {
        AxisLimits {
            lower: self.lower[i],
            upper: self.upper[i],
            velocity: self.velocity[i],
            acceleration: self.acceleration[i],
            jerk: self.jerk[i],
        }
    }

    /// The first joint of `q` outside its position limits, with its value.
    pub fn outside(&self, q: &[f64; JOINTS]) -> Option<(usize, f64)> {
        (0..JOINTS)
            .find(|&i| !(q[i].is_finite() && q[i] >= self.lower[i] && q[i] <= self.upper[i]))
            .map(|i| (i, q[i]))
    }
}

/// A joint's position, velocity and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointMotion {
    pub q: f64,
    pub v: f64,
    pub a: f64,
}

/// What held a joint back in one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Limited {
    /// The acceleration or jerk limit kept it from its target velocity.
    pub dynamics: bool,
    /// It braked to stay able to stop before its position limit.
    pub position: bool,
}

/// Steps of a stop simulated at most; a stop from any velocity within the limits of the
/// arms modelled here takes a few hundred 1 ms steps.
const MAX_STOP_STEPS: usize = 100_000;

/// One step of velocity tracking: the acceleration that, held for this step and then
/// ramped to zero at the jerk limit, lands on the target, within the acceleration limit and
/// the jerk limit from the last acceleration. Lands exactly once close enough, so a stop
/// ends at exactly zero velocity and acceleration.
fn track(v: f64, a: f64, target: f64, l: &AxisLimits, dt: f64) -> (f64, f64) {
    let jdt = l.jerk * dt;
    // Aim a hair inside the velocity limit: the landing law may overshoot its target by
    // up to one jerk step.
    let target = target.clamp(-l.velocity + jdt * dt, l.velocity - jdt * dt);
    let exact = (target - v) / dt;
    if (exact - a).abs() <= jdt && exact.abs() <= jdt.min(l.acceleration) {
        return (target, exact);
    }
    let e = target - v;
    let landing = e.signum() * l.jerk * ((dt * dt + 2.0 * e.abs() / l.jerk).sqrt() - dt);
    let a_new = landing
        .clamp(a - jdt, a + jdt)
        .clamp(-l.acceleration, l.acceleration);
    let v_new = v + a_new * dt;
    if v_new.abs() <= l.velocity {
        (v_new, a_new)
    } else {
        // Unreachable from states inside the limits (the aim above leaves room); kept so that
        // no state at all can be commanded past the velocity limit.
        let v_new = v_new.clamp(-l.velocity, l.velocity);
        (v_new, (v_new - v) / dt)
    }
}

/// The lowest and highest position a joint passes through while stopping from `m`.
fn stop_excursion(m: JointMotion, l: &AxisLimits, dt: f64) -> (f64, f64) {
    let (mut q, mut v, mut a) = (m.q, m.v, m.a);
    let (mut lo, mut hi) = (q, q);
    for _ in 0..MAX_STOP_STEPS {
        if v == 0.0 && a == 0.0 {
            return (lo, hi);
        }
        (v, a) = track(v, a, 0.0, l, dt);
        q += v * dt;
        lo = lo.min(q);
        hi = hi.max(q);
    }
    (f64::NEG_INFINITY, f64::INFINITY)
}

/// A bound on how far a joint can travel while stopping, cheap enough to skip the
/// simulation when the joint is far from both limits.
fn stop_distance_bound(m: JointMotion, l: &AxisLimits, dt: f64) -> f64 {
    let reversal = 2.0 * l.acceleration / l.jerk + 2.0 * dt;
    let peak = m.v.abs() + l.acceleration * reversal;
    peak * (reversal + peak / l.acceleration + 2.0 * dt)
}

fn stops_inside(m: JointMotion, l: &AxisLimits, dt: f64) -> bool {
    if !(m.q >= l.lower && m.q <= l.upper) {
        return false;
    }
    let bound = stop_distance_bound(m, l, dt);
    if m.q - bound > l.lower && m.q + bound < l.upper {
        return true;
    }
    let (lo, hi) = stop_excursion(m, l, dt);
    lo >= l.lower && hi <= l.upper
}

/// One control step of one joint towards `target` velocity. The joint stays within every
/// limit as long as it starts at rest inside its position limits (or in a state that one
/// step of this function produced).
pub fn step_joint(m: JointMotion, target: f64, l: &AxisLimits, dt: f64) -> (JointMotion, Limited) {
    let target = if target.is_finite() { target } else { 0.0 };
    let (v, a) = track(m.v, m.a, target, l, dt);
    let candidate = JointMotion {
        q: m.q + v * dt,
        v,
        a,
    };
    if stops_inside(candidate, l, dt) {
        let dynamics = (v - target.clamp(-l.velocity, l.velocity)).abs() > 1e-12;
        return (
            candidate,
            Limited {
                dynamics,
                position: false,
            },
        );
    }
    let (v, a) = track(m.v, m.a, 0.0, l, dt);
    let braking = JointMotion {
        q: m.q + v * dt,
        v,
        a,
    };
    (
        braking,
        Limited {
            dynamics: true,
            position: true,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arm::panda::PANDA;
    use proptest::prelude::*;

    const DT: f64 = 1e-3;

    fn within(m: &JointMotion, prev: &JointMotion, l: &AxisLimits) -> Result<(), String> {
        let tol = 1e-9;
        if !(m.q >= l.lower - tol && m.q <= l.upper + tol) {
            return Err(format!(
                "position {} outside [{}, {}]",
                m.q, l.lower, l.upper
            ));
        }
        if m.v.abs() > l.velocity * (1.0 + tol) {
            return Err(format!("velocity {} beyond {}", m.v, l.velocity));
        }
        if m.a.abs() > l.acceleration * (1.0 + tol) {
            return Err(format!("acceleration {} beyond {}", m.a, l.acceleration));
        }
        let jerk = (m.a - prev.a).abs() / DT;
        if jerk > l.jerk * (1.0 + 1e-6) {
            return Err(format!("jerk {jerk} beyond {}", l.jerk));
        }
        Ok(())
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Any sequence of targets, however wild (NaN, infinite, huge, flipping), from any
        /// start at rest inside the limits: no joint ever leaves a limit.
        #[test]
        fn no_target_sequence_takes_a_joint_past_a_limit(
            joint in 0..JOINTS,
            start in 0.0f64..1.0,
            targets in prop::collection::vec(
                prop_oneof![
                    -5.0f64..5.0,
                    Just(f64::NAN),
                    Just(f64::INFINITY),
                    Just(-1e300),
                    Just(0.0),
                ],
                1..40,
            ),
            hold in 1usize..400,
        ) {
            let l = PANDA.limits.axis(joint);
            let mut m = JointMotion { q: l.lower + start * (l.upper - l.lower), v: 0.0, a: 0.0 };
            for target in targets {
                for _ in 0..hold {
                    let (next, _) = step_joint(m, target, &l, DT);
                    within(&next, &m, &l).map_err(TestCaseError::fail)?;
                    m = next;
                }
            }
        }
    }

    #[test]
    fn a_stop_ends_at_exactly_zero_within_the_limits() {
        let l = PANDA.limits.axis(0);
        let mut m = JointMotion {
            q: 0.0,
            v: 0.0,
            a: 0.0,
        };
        for _ in 0..500 {
            m = step_joint(m, l.velocity, &l, DT).0;
        }
        assert!((m.v - l.velocity).abs() < 1e-2, "reached full speed: {m:?}");
        let mut steps = 0;
        while m.v != 0.0 || m.a != 0.0 {
            let next = step_joint(m, 0.0, &l, DT).0;
            within(&next, &m, &l).unwrap();
            m = next;
            steps += 1;
            assert!(steps < 1000, "stop did not end");
        }
        // At best v/a_max plus the jerk ramps: 2.175/15 s + 2 ms.
        let t = steps as f64 * DT;
        assert!(t > 0.14 && t < 0.16, "stop took {t} s");
    }

    #[test]
    fn tracking_reaches_its_target_and_holds_it() {
        let l = PANDA.limits.axis(3);
        let mut m = JointMotion {
            q: -1.5,
            v: 0.0,
            a: 0.0,
        };
        for _ in 0..200 {
            m = step_joint(m, 0.3, &l, DT).0;
        }
        assert_eq!((m.v, m.a), (0.3, 0.0));
    }

    #[test]
    fn a_joint_driven_at_its_limit_stops_short_of_it() {
        let l = PANDA.limits.axis(1);
        let mut m = JointMotion {
            q: 1.0,
            v: 0.0,
            a: 0.0,
        };
        let mut braked = false;
        for _ in 0..3000 {
            let (next, lim) = step_joint(m, l.velocity, &l, DT);
            braked |= lim.position;
            m = next;
        }
        assert!(braked);
        assert!(m.q <= l.upper && m.q > l.upper - 0.05, "{m:?}");
        assert_eq!(m.v, 0.0);
    }
}
