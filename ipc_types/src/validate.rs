//! The checks every receiver applies before a message reaches computation. A foreign process
//! may write anything into shared memory; nothing non-finite, out of range or inconsistent
//! gets past these.

use crate::messages::{
    Command, GoalSet, HandPose, Intent, JointState, ObstacleSet, RobotState, MAX_GOALS, MAX_JOINTS,
    MAX_OBSTACLES, NONE,
};

/// Bounds of plausible values. The defaults fit a tabletop arm; a receiver may widen them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Largest |position| component, metres.
    pub max_position: f64,
    /// Largest |velocity| component, m/s.
    pub max_speed: f64,
    /// How far a stamp may lie in the receiver's future (clock skew between cores), ns.
    pub max_future_ns: u64,
    /// How old a stamp may be at receive time, ns: older data describes a hand or an arm
    /// that has moved on since (a stalled writer, a replayed recording, a wrong clock).
    pub max_age_ns: u64,
    /// Tolerance on the norm of a quaternion.
    pub quaternion_tolerance: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_position: 100.0,
            max_speed: 100.0,
            max_future_ns: 1_000_000_000,
            max_age_ns: 2_000_000_000,
            quaternion_tolerance: 1e-2,
        }
    }
}

/// Why a message was refused, naming the message and the field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ValidationError {
    #[error("{message}.{field} is not finite")]
    NotFinite {
        message: &'static str,
        field: &'static str,
    },
    #[error("{message}.{field} = {value} exceeds the limit {limit}")]
    OutOfRange {
        message: &'static str,
        field: &'static str,
        value: f64,
        limit: f64,
    },
    #[error("{message}.count = {count} exceeds MAX_GOALS = {MAX_GOALS}")]
    Count { message: &'static str, count: u32 },
    #[error("{message}.count = {count} exceeds MAX_OBSTACLES = {MAX_OBSTACLES}")]
    ObstacleCount { message: &'static str, count: u32 },
    #[error("{message}.count = {count} is not in 1..={MAX_JOINTS} (MAX_JOINTS)")]
    JointCount { message: &'static str, count: u32 },
    #[error("{message}.{field} = {value} is not a valid index below {count}")]
    Index {
        message: &'static str,
        field: &'static str,
        value: u32,
        count: u32,
    },
    #[error("{message}.{field} = {stamp} ns is implausible ({reason}; now {now} ns)")]
    Stamp {
        message: &'static str,
        field: &'static str,
        stamp: u64,
        now: u64,
        reason: &'static str,
    },
    #[error("{message}.{field} sum to {sum}, expected 1")]
    Sum {
        message: &'static str,
        field: &'static str,
        sum: f64,
    },
    #[error("{message}.orientation has norm {norm}, expected a unit quaternion")]
    Quaternion { message: &'static str, norm: f64 },
    #[error("service prefix {prefix:?} {reason}")]
    Prefix {
        prefix: String,
        reason: &'static str,
    },
}

/// The kinds of bad or noteworthy input a receiver counts, one counter each. Refused kinds
/// never reach computation; the others are accepted and counted so an operator sees them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum IssueKind {
    /// A NaN or infinite value.
    NotFinite,
    /// An absurd magnitude, or a probability, confidence or α outside [0, 1].
    OutOfRange,
    /// A goal count above [`MAX_GOALS`].
    GoalCount,
    /// `Intent::best` not below `count`.
    BadIndex,
    /// An orientation that is not a unit quaternion.
    BadQuaternion,
    /// A zero stamp.
    StampZero,
    /// A stamp further in the receiver's future than `Limits::max_future_ns`.
    StampFuture,
    /// A stamp older than `Limits::max_age_ns` at receive time.
    StampPast,
    /// A seq below the newest seen, with an older stamp: a stale or reordered message.
    SeqBackwards,
    /// The newest seq seen, again: a duplicate.
    SeqRepeat,
    /// A seq more than one above the newest: accepted, the skipped ones count as missing.
    SeqJump,
    /// A lower seq with a newer stamp: the writer restarted; accepted.
    SeqRestart,
    /// A new goal set while running: accepted, predictors re-target.
    GoalSetChanged,
    /// An intent computed on a goal set other than the current one: never blended.
    GoalSetMismatch,
    /// A command faster than the configured speed limit: refused by the actuator.
    SpeedLimit,
    /// A pose flagged tracking lost: accepted, answered with a hold (zero velocity, α = 0).
    TrackingLost,
    /// A pose at exactly the previous position (hand at rest): accepted; the direction of
    /// motion is undefined, so predictors must not divide by its length.
    AtRest,
    /// A pose while no goal set is known: accepted; the intent says `NO_GOALS` and nothing
    /// is assisted until a set arrives (a goal publisher gone, or never started).
    NoGoalSet,
    /// A new obstacle set while running: accepted, the plan, the predictors and the
    /// fixture take it.
    ObstaclesChanged,
    /// Anything else a validation refused.
    Other,
}

impl IssueKind {
    pub const ALL: [IssueKind; 20] = [
        IssueKind::NotFinite,
        IssueKind::OutOfRange,
        IssueKind::GoalCount,
        IssueKind::BadIndex,
        IssueKind::BadQuaternion,
        IssueKind::StampZero,
        IssueKind::StampFuture,
        IssueKind::StampPast,
        IssueKind::SeqBackwards,
        IssueKind::SeqRepeat,
        IssueKind::SeqJump,
        IssueKind::SeqRestart,
        IssueKind::GoalSetChanged,
        IssueKind::GoalSetMismatch,
        IssueKind::SpeedLimit,
        IssueKind::TrackingLost,
        IssueKind::AtRest,
        IssueKind::NoGoalSet,
        IssueKind::ObstaclesChanged,
        IssueKind::Other,
    ];

    /// Position in [`IssueKind::ALL`], for arrays of counters.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The key in reports (`snake_case`, stable).
    pub fn name(self) -> &'static str {
        match self {
            IssueKind::NotFinite => "not_finite",
            IssueKind::OutOfRange => "out_of_range",
            IssueKind::GoalCount => "goal_count",
            IssueKind::BadIndex => "bad_index",
            IssueKind::BadQuaternion => "bad_quaternion",
            IssueKind::StampZero => "stamp_zero",
            IssueKind::StampFuture => "stamp_future",
            IssueKind::StampPast => "stamp_past",
            IssueKind::SeqBackwards => "seq_backwards",
            IssueKind::SeqRepeat => "seq_repeat",
            IssueKind::SeqJump => "seq_jump",
            IssueKind::SeqRestart => "seq_restart",
            IssueKind::GoalSetChanged => "goal_set_changed",
            IssueKind::GoalSetMismatch => "goal_set_mismatch",
            IssueKind::SpeedLimit => "speed_limit",
            IssueKind::TrackingLost => "tracking_lost",
            IssueKind::AtRest => "at_rest",
            IssueKind::NoGoalSet => "no_goal_set",
            IssueKind::ObstaclesChanged => "obstacles_changed",
            IssueKind::Other => "other",
        }
    }

    /// A few words for log lines.
    pub fn describe(self) -> &'static str {
        match self {
            IssueKind::NotFinite => "value not finite",
            IssueKind::OutOfRange => "value out of range",
            IssueKind::GoalCount => "goal count above MAX_GOALS",
            IssueKind::BadIndex => "index out of range",
            IssueKind::BadQuaternion => "not a unit quaternion",
            IssueKind::StampZero => "zero stamp",
            IssueKind::StampFuture => "stamp in the future",
            IssueKind::StampPast => "stamp in the far past",
            IssueKind::SeqBackwards => "seq went backwards",
            IssueKind::SeqRepeat => "seq repeated",
            IssueKind::SeqJump => "seq jumped, the skipped ones count as missing",
            IssueKind::SeqRestart => "writer restarted its seq",
            IssueKind::GoalSetChanged => "goal set changed",
            IssueKind::GoalSetMismatch => "computed on another goal set",
            IssueKind::SpeedLimit => "faster than the speed limit",
            IssueKind::TrackingLost => "tracking lost, answered with a hold",
            IssueKind::AtRest => "hand at rest (zero motion)",
            IssueKind::NoGoalSet => {
                "no goal set known, nothing assisted (is a goal publisher running?)"
            }
            IssueKind::ObstaclesChanged => "obstacle set changed",
            IssueKind::Other => "invalid",
        }
    }

    /// Whether messages of this kind are dropped (rather than accepted and counted).
    pub fn is_refusal(self) -> bool {
        !matches!(
            self,
            IssueKind::SeqJump
                | IssueKind::SeqRestart
                | IssueKind::GoalSetChanged
                | IssueKind::AtRest
                | IssueKind::NoGoalSet
                | IssueKind::ObstaclesChanged
        )
    }
}

impl ValidationError {
    /// The counter this refusal goes to.
    pub fn kind(&self) -> IssueKind {
        match self {
            ValidationError::NotFinite { .. } => IssueKind::NotFinite,
            ValidationError::OutOfRange { .. }
            | ValidationError::Sum { .. }
            | ValidationError::JointCount { .. }
            | ValidationError::ObstacleCount { .. } => IssueKind::OutOfRange,
            ValidationError::Count { .. } => IssueKind::GoalCount,
            ValidationError::Index { .. } => IssueKind::BadIndex,
            ValidationError::Quaternion { .. } => IssueKind::BadQuaternion,
            ValidationError::Stamp { reason, .. } => match *reason {
                "zero" => IssueKind::StampZero,
                "in the future" => IssueKind::StampFuture,
                "in the far past" => IssueKind::StampPast,
                _ => IssueKind::Other,
            },
            ValidationError::Prefix { .. } => IssueKind::Other,
        }
    }

    /// The message type refused ("HandPose", …).
    pub fn message(&self) -> &'static str {
        match self {
            ValidationError::NotFinite { message, .. }
            | ValidationError::OutOfRange { message, .. }
            | ValidationError::Count { message, .. }
            | ValidationError::JointCount { message, .. }
            | ValidationError::ObstacleCount { message, .. }
            | ValidationError::Index { message, .. }
            | ValidationError::Stamp { message, .. }
            | ValidationError::Sum { message, .. }
            | ValidationError::Quaternion { message, .. } => message,
            ValidationError::Prefix { .. } => "prefix",
        }
    }
}

fn finite_vec(
    message: &'static str,
    field: &'static str,
    v: &[f64],
    limit: f64,
) -> Result<(), ValidationError> {
    for &x in v {
        if !x.is_finite() {
            return Err(ValidationError::NotFinite { message, field });
        }
        if x.abs() > limit {
            return Err(ValidationError::OutOfRange {
                message,
                field,
                value: x,
                limit,
            });
        }
    }
    Ok(())
}

fn stamp(
    message: &'static str,
    field: &'static str,
    stamp: u64,
    now: u64,
    limits: &Limits,
) -> Result<(), ValidationError> {
    let err = |reason| {
        Err(ValidationError::Stamp {
            message,
            field,
            stamp,
            now,
            reason,
        })
    };
    if stamp == 0 {
        return err("zero");
    }
    if stamp > now.saturating_add(limits.max_future_ns) {
        return err("in the future");
    }
    if now > stamp.saturating_add(limits.max_age_ns) {
        return err("in the far past");
    }
    Ok(())
}

fn unit_interval(
    message: &'static str,
    field: &'static str,
    x: f64,
) -> Result<(), ValidationError> {
    if !x.is_finite() {
        return Err(ValidationError::NotFinite { message, field });
    }
    if !(0.0..=1.0 + 1e-9).contains(&x) {
        return Err(ValidationError::OutOfRange {
            message,
            field,
            value: x,
            limit: 1.0,
        });
    }
    Ok(())
}

impl HandPose {
    /// Finite, bounded position; unit quaternion; plausible stamp at receive time `now_ns`.
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "HandPose";
        stamp(M, "stamp_ns", self.stamp_ns, now_ns, limits)?;
        finite_vec(M, "position", &self.position, limits.max_position)?;
        finite_vec(M, "orientation", &self.orientation, 2.0)?;
        let norm = self.orientation.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > limits.quaternion_tolerance {
            return Err(ValidationError::Quaternion { message: M, norm });
        }
        Ok(())
    }
}

impl GoalSet {
    /// count ≤ MAX_GOALS and every valid position finite and bounded.
    pub fn validate(&self, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "GoalSet";
        if self.count as usize > MAX_GOALS {
            return Err(ValidationError::Count {
                message: M,
                count: self.count,
            });
        }
        for p in self.valid_positions() {
            finite_vec(M, "positions", p, limits.max_position)?;
        }
        Ok(())
    }
}

impl ObstacleSet {
    /// count ≤ MAX_OBSTACLES, every valid centre finite and bounded, every valid radius
    /// positive, finite and bounded.
    pub fn validate(&self, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "ObstacleSet";
        if self.count as usize > MAX_OBSTACLES {
            return Err(ValidationError::ObstacleCount {
                message: M,
                count: self.count,
            });
        }
        for (c, r) in self.spheres() {
            finite_vec(M, "centers", &c, limits.max_position)?;
            finite_vec(M, "radii", &[r], limits.max_position)?;
            if r <= 0.0 {
                return Err(ValidationError::OutOfRange {
                    message: M,
                    field: "radii",
                    value: r,
                    limit: 0.0,
                });
            }
        }
        Ok(())
    }
}

impl Intent {
    /// count ≤ MAX_GOALS, best < count (or NONE), probabilities and confidence in [0, 1],
    /// probabilities summing to 1 (to 1e-6) when there are any, bounded plan, plausible
    /// stamps.
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "Intent";
        stamp(M, "stamp_ns", self.stamp_ns, now_ns, limits)?;
        stamp(M, "sent_ns", self.sent_ns, now_ns, limits)?;
        if self.count as usize > MAX_GOALS {
            return Err(ValidationError::Count {
                message: M,
                count: self.count,
            });
        }
        if self.best != NONE && self.best >= self.count {
            return Err(ValidationError::Index {
                message: M,
                field: "best",
                value: self.best,
                count: self.count,
            });
        }
        unit_interval(M, "confidence", self.confidence)?;
        let probabilities = &self.probabilities[..self.count as usize];
        for &p in probabilities {
            unit_interval(M, "probabilities", p)?;
        }
        let sum: f64 = probabilities.iter().sum();
        if !probabilities.is_empty() && (sum - 1.0).abs() > 1e-6 {
            return Err(ValidationError::Sum {
                message: M,
                field: "probabilities",
                sum,
            });
        }
        finite_vec(
            M,
            "planned_velocity",
            &self.planned_velocity,
            limits.max_speed,
        )
    }
}

impl Command {
    /// Finite, bounded velocities; α in [0, 1]; plausible stamps.
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "Command";
        stamp(M, "stamp_ns", self.stamp_ns, now_ns, limits)?;
        stamp(M, "sent_ns", self.sent_ns, now_ns, limits)?;
        finite_vec(M, "velocity", &self.velocity, limits.max_speed)?;
        finite_vec(M, "user_velocity", &self.user_velocity, limits.max_speed)?;
        finite_vec(
            M,
            "planned_velocity",
            &self.planned_velocity,
            limits.max_speed,
        )?;
        unit_interval(M, "alpha", self.alpha)
    }
}

impl RobotState {
    /// Finite, bounded position and velocity; plausible stamp.
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "RobotState";
        stamp(M, "stamp_ns", self.stamp_ns, now_ns, limits)?;
        finite_vec(M, "position", &self.position, limits.max_position)?;
        finite_vec(M, "velocity", &self.velocity, limits.max_speed)
    }
}

/// Largest |joint position| accepted, rad: revolute joints of real arms stay within a few
/// turns; beyond this a value is garbage, not a pose.
const MAX_JOINT_POSITION: f64 = 4.0 * std::f64::consts::PI;

impl JointState {
    /// 1 ≤ count ≤ MAX_JOINTS; the joints in use finite and bounded (positions within two
    /// turns, velocities within the speed limit); plausible stamp.
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        const M: &str = "JointState";
        stamp(M, "stamp_ns", self.stamp_ns, now_ns, limits)?;
        let n = self.count as usize;
        if n == 0 || n > MAX_JOINTS {
            return Err(ValidationError::JointCount {
                message: M,
                count: self.count,
            });
        }
        finite_vec(M, "position", &self.position[..n], MAX_JOINT_POSITION)?;
        finite_vec(M, "velocity", &self.velocity[..n], limits.max_speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const NOW: u64 = 10_000_000_000;

    fn pose() -> HandPose {
        HandPose {
            seq: 1,
            stamp_ns: NOW - 1000,
            position: [0.1, 0.2, 0.3],
            ..HandPose::default()
        }
    }

    #[test]
    fn good_pose_passes_and_bad_fields_are_named() {
        let l = Limits::default();
        assert!(pose().validate(NOW, &l).is_ok());
        let mut p = pose();
        p.position[1] = f64::NAN;
        assert_eq!(
            p.validate(NOW, &l),
            Err(ValidationError::NotFinite {
                message: "HandPose",
                field: "position"
            })
        );
        let mut p = pose();
        p.position[0] = 1e6;
        assert!(matches!(
            p.validate(NOW, &l),
            Err(ValidationError::OutOfRange {
                field: "position",
                ..
            })
        ));
        let mut p = pose();
        p.orientation = [0.0; 4];
        assert!(matches!(
            p.validate(NOW, &l),
            Err(ValidationError::Quaternion { .. })
        ));
        let mut p = pose();
        p.stamp_ns = 0;
        assert!(matches!(
            p.validate(NOW, &l),
            Err(ValidationError::Stamp { .. })
        ));
        let mut p = pose();
        p.stamp_ns = NOW + 5_000_000_000;
        let e = p.validate(NOW, &l).unwrap_err();
        assert!(e.to_string().contains("future"));
        assert_eq!(e.kind(), IssueKind::StampFuture);
        let mut p = pose();
        p.stamp_ns = NOW - l.max_age_ns - 1;
        let e = p.validate(NOW, &l).unwrap_err();
        assert!(e.to_string().contains("far past"), "{e}");
        assert_eq!((e.kind(), e.message()), (IssueKind::StampPast, "HandPose"));
        p.stamp_ns = NOW - l.max_age_ns;
        assert!(
            p.validate(NOW, &l).is_ok(),
            "exactly max_age old is accepted"
        );
    }

    #[test]
    fn issue_kinds_are_indexed_and_named_uniquely() {
        for (i, k) in IssueKind::ALL.iter().enumerate() {
            assert_eq!(k.index(), i);
        }
        let mut names: Vec<&str> = IssueKind::ALL.iter().map(|k| k.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), IssueKind::ALL.len());
        assert!(IssueKind::NotFinite.is_refusal() && !IssueKind::SeqJump.is_refusal());
    }

    #[test]
    fn goal_set_count_is_bounded() {
        let l = Limits::default();
        let mut g = GoalSet::from_positions(1, &[[0.0; 3], [1.0, 0.0, 0.0]]).unwrap();
        assert!(g.validate(&l).is_ok());
        let over = MAX_GOALS as u32 + 1;
        g.count = over;
        assert!(matches!(
            g.validate(&l),
            Err(ValidationError::Count { count, .. }) if count == over
        ));
        assert_eq!(g.valid_positions().len(), MAX_GOALS);
        assert!(GoalSet::from_positions(1, &[[0.0; 3]; MAX_GOALS + 1]).is_none());
        assert!(GoalSet::from_positions(1, &[[0.0; 3]; MAX_GOALS]).is_some());
        let mut g = GoalSet::from_positions(1, &[[0.0; 3]]).unwrap();
        g.positions[0][2] = f64::INFINITY;
        assert!(g.validate(&l).is_err());
        // Garbage past count is ignored.
        g.positions[0][2] = 0.0;
        g.positions[5][0] = f64::NAN;
        assert!(g.validate(&l).is_ok());
    }

    #[test]
    fn intent_and_command_checks() {
        let l = Limits::default();
        let mut i = Intent {
            seq: 3,
            stamp_ns: NOW - 10,
            sent_ns: NOW - 5,
            count: 2,
            best: 1,
            confidence: 0.5,
            ..Intent::default()
        };
        i.probabilities[0] = 0.25;
        i.probabilities[1] = 0.75;
        assert!(i.validate(NOW, &l).is_ok());
        i.best = 2;
        assert!(matches!(
            i.validate(NOW, &l),
            Err(ValidationError::Index { .. })
        ));
        i.best = NONE;
        assert!(i.validate(NOW, &l).is_ok());
        i.confidence = 1.5;
        assert!(i.validate(NOW, &l).is_err());
        i.confidence = 0.5;
        i.probabilities[1] = 0.9;
        let e = i.validate(NOW, &l).unwrap_err();
        assert!(matches!(e, ValidationError::Sum { .. }), "{e}");
        assert_eq!(e.kind(), IssueKind::OutOfRange);
        i.probabilities[1] = f64::NAN;
        assert!(i.validate(NOW, &l).is_err());

        let mut c = Command {
            seq: 3,
            stamp_ns: NOW - 10,
            sent_ns: NOW - 5,
            alpha: 0.3,
            ..Command::default()
        };
        assert!(c.validate(NOW, &l).is_ok());
        c.velocity[0] = 1e9;
        assert!(c.validate(NOW, &l).is_err());
        c.velocity[0] = 0.0;
        c.alpha = -0.1;
        assert!(c.validate(NOW, &l).is_err());
    }

    #[test]
    fn a_joint_state_needs_a_count_and_finite_joints() {
        let l = Limits::default();
        let mut j = JointState {
            seq: 1,
            stamp_ns: NOW - 1000,
            count: 7,
            ..JointState::default()
        };
        assert!(j.validate(NOW, &l).is_ok());
        j.velocity[6] = f64::INFINITY;
        assert_eq!(
            j.validate(NOW, &l).unwrap_err().to_string(),
            "JointState.velocity is not finite"
        );
        // Past the joints in use nothing is read.
        j.velocity[6] = 0.0;
        j.position[7] = f64::NAN;
        assert!(j.validate(NOW, &l).is_ok());
        j.count = 9;
        assert_eq!(
            j.validate(NOW, &l).unwrap_err().to_string(),
            "JointState.count = 9 is not in 1..=8 (MAX_JOINTS)"
        );
    }
}
