//! The per-pose computation of the `blend` service: the user's command u_T from the poses,
//! the intent answering the same pose, u* = (1 − α) u_T + α p_T with α and p_T shaped by the
//! configured arbitration ([`Arbitration`]: the same code the closed-loop study measures).
//! IPC-free and allocation-free.
//!
//! Why blend takes u_T from the poses itself rather than from the intent (infer derives the
//! same velocity for its window, with the same `runtime::stamps::finite_difference_dt`):
//! blend must command the user's own motion when no fresh intent answers a pose — infer
//! late, overrun, restarted or gone — so u_T cannot travel with the intent. The difference
//! is two subtractions per pose; the rule for its time step is the runtime's one function.

use glam::DVec3;
use ipc_types::{command_flags, hand_pose_flags, GoalSet, HandPose, Intent, MAX_GOALS, NONE};

use crate::assist::{clamp_speed, goal_clearances, Arbitration, AssistConfig, Prediction};
use crate::runtime::stamps::finite_difference_dt;

/// A pose waiting for its intent, with the user's command derived from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PendingPose {
    pub seq: u64,
    pub stamp_ns: u64,
    /// u_T: the hand's velocity by finite differences, m/s.
    pub user_velocity: DVec3,
    /// The device lost tracking: its position is stale, so the arm holds (u* = 0, α = 0).
    pub hold: bool,
}

/// Blend state between poses.
#[derive(Debug, Clone)]
pub struct BlendStep {
    assist: AssistConfig,
    /// The arbitration's state over the approach (reset with a new goal set or a lost
    /// tracking).
    arbitration: Arbitration,
    max_intent_age_ns: u64,
    period_ns: u64,
    goal_ids: [u32; MAX_GOALS],
    /// Each goal's distance to its nearest other goal, for the arbitration's lead.
    clearances: [f64; MAX_GOALS],
    goal_count: usize,
    goal_version: Option<u64>,
    last: Option<(u64, u64, DVec3)>,
}

impl BlendStep {
    /// `period_ns`: the nominal pose period, which bounds the time step of the finite
    /// differences from below (poses delivered in a burst after a stall carry stamps
    /// microseconds apart, not their capture interval).
    pub fn new(assist: AssistConfig, max_intent_age_ns: u64, period_ns: u64) -> Self {
        Self {
            assist,
            arbitration: Arbitration::new(assist),
            max_intent_age_ns,
            period_ns,
            goal_ids: [NONE; MAX_GOALS],
            clearances: [f64::INFINITY; MAX_GOALS],
            goal_count: 0,
            goal_version: None,
            last: None,
        }
    }

    /// Remembers the ids of a (validated) goal set, to name the predicted goal.
    pub fn set_goals(&mut self, set: &GoalSet) {
        // On the stack: a goal set's arrival is on the hot path too (no allocation).
        let mut positions = [DVec3::ZERO; MAX_GOALS];
        for (p, q) in positions.iter_mut().zip(set.valid_positions()) {
            *p = DVec3::from_array(*q);
        }
        self.goal_count = set.valid_positions().len();
        self.goal_ids[..self.goal_count].copy_from_slice(&set.ids[..self.goal_count]);
        goal_clearances(&positions[..self.goal_count], &mut self.clearances);
        if self.goal_version != Some(set.version) {
            self.arbitration.reset();
        }
        self.goal_version = Some(set.version);
    }

    /// The version of the current goal set, `None` before the first.
    pub fn goal_version(&self) -> Option<u64> {
        self.goal_version
    }

    pub fn goal_count(&self) -> usize {
        self.goal_count
    }

    /// Whether `intent` was computed on the current goal set (same version and count), the
    /// condition for blending it: an intent for another set names other goals.
    #[inline]
    pub fn matches_goals(&self, intent: &Intent) -> bool {
        self.goal_version == Some(intent.goal_set_version)
            && intent.count as usize == self.goal_count
    }

    /// When a pose captured at `stamp_ns` stops waiting for its intent.
    #[inline]
    pub fn deadline_ns(&self, pending: &PendingPose) -> u64 {
        pending.stamp_ns.saturating_add(self.max_intent_age_ns)
    }

    /// Derives u_T from a (validated) pose and the previous one. A pose flagged tracking
    /// lost is answered with a hold and breaks the finite differences, so the jump to the
    /// re-acquired position is not taken for motion.
    #[inline]
    pub fn on_pose(&mut self, pose: &HandPose) -> PendingPose {
        if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
            self.last = None;
            self.arbitration.reset();
            return PendingPose {
                seq: pose.seq,
                stamp_ns: pose.stamp_ns,
                user_velocity: DVec3::ZERO,
                hold: true,
            };
        }
        let position = DVec3::from_array(pose.position);
        let user_velocity = match self.last {
            Some((seq, stamp, prev)) if pose.seq > seq && pose.stamp_ns > stamp => {
                let dt =
                    finite_difference_dt(pose.stamp_ns - stamp, pose.seq - seq, self.period_ns);
                if dt < 1.0 {
                    clamp_speed((position - prev) / dt, self.assist.speed_limit)
                } else {
                    DVec3::ZERO
                }
            }
            _ => DVec3::ZERO,
        };
        self.last = Some((pose.seq, pose.stamp_ns, position));
        PendingPose {
            seq: pose.seq,
            stamp_ns: pose.stamp_ns,
            user_velocity,
            hold: false,
        }
    }

    /// The command for `pending`. The intent is used only when it answers this very pose, on
    /// the current goal set, and is no older than the configured age at `now_ns`; otherwise
    /// the user's command passes through (α = 0, flag intent stale). `sent_ns` is left for
    /// the sender.
    #[inline]
    pub fn command(
        &mut self,
        pending: &PendingPose,
        intent: Option<&Intent>,
        now_ns: u64,
    ) -> ipc_types::Command {
        let mut cmd = ipc_types::Command {
            seq: pending.seq,
            stamp_ns: pending.stamp_ns,
            ..ipc_types::Command::default()
        };
        if pending.hold {
            cmd.flags = command_flags::INTENT_STALE;
            return cmd;
        }
        let usable = intent.filter(|i| {
            i.seq == pending.seq && now_ns <= self.deadline_ns(pending) && self.matches_goals(i)
        });
        let (planned, prediction, goal_id) = match usable {
            Some(i) => {
                let best = Some(i.best as usize).filter(|&b| b < self.goal_count);
                let goal_id = best.map_or(NONE, |b| self.goal_ids[b]);
                let clearance = best.map_or(f64::INFINITY, |b| self.clearances[b]);
                let prediction = Prediction::new(i.confidence, clearance);
                (DVec3::from_array(i.planned_velocity), prediction, goal_id)
            }
            None => {
                cmd.flags |= command_flags::INTENT_STALE;
                let none = Prediction::new(0.0, f64::INFINITY);
                (DVec3::ZERO, none, NONE)
            }
        };
        let (velocity, alpha, planned) = if usable.is_some() {
            let dt = self.period_ns as f64 * 1e-9;
            let a = self
                .arbitration
                .step(pending.user_velocity, planned, prediction, dt);
            // The plan as the arbitration blended it (paced, shaped), for the log.
            (a.velocity, a.alpha, a.plan)
        } else {
            // No intent: the user passes (the arbitration's evidence waits for one).
            let b = crate::assist::blend(&self.assist, pending.user_velocity, planned, 0.0);
            (b.velocity, b.alpha, planned)
        };
        cmd.velocity = velocity.to_array();
        cmd.user_velocity = pending.user_velocity.to_array();
        cmd.planned_velocity = planned.to_array();
        cmd.alpha = alpha;
        cmd.goal_id = goal_id;
        if alpha > 0.0 {
            cmd.flags |= command_flags::ASSISTED;
        }
        cmd
    }
}

impl super::goal_input::GoalSink for BlendStep {
    fn goal_version(&self) -> Option<u64> {
        BlendStep::goal_version(self)
    }

    fn set_goals(&mut self, set: &GoalSet) {
        BlendStep::set_goals(self, set)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(seq: u64, x: f64) -> HandPose {
        HandPose {
            seq,
            stamp_ns: 1_000_000_000 + seq * 10_000_000,
            position: [x, 0.0, 0.0],
            ..HandPose::default()
        }
    }

    /// The paper's arbitration: α from the confidence alone, so one step shows the blend.
    fn setup() -> BlendStep {
        let mut b = BlendStep::new(AssistConfig::paper(), 5_000_000, 10_000_000);
        let set = GoalSet {
            ids: [7; MAX_GOALS],
            ..GoalSet::from_positions(3, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).unwrap()
        };
        b.set_goals(&set);
        b
    }

    fn intent(seq: u64, stamp_ns: u64, version: u64) -> Intent {
        Intent {
            seq,
            stamp_ns,
            goal_set_version: version,
            count: 2,
            best: 1,
            confidence: 1.0,
            planned_velocity: [0.0, 0.2, 0.0],
            ..Intent::default()
        }
    }

    #[test]
    fn blends_with_the_matching_fresh_intent() {
        let mut b = setup();
        b.on_pose(&pose(1, 0.0));
        let p = b.on_pose(&pose(2, 0.001));
        assert!((p.user_velocity.x - 0.1).abs() < 1e-9);
        let c = b.command(&p, Some(&intent(2, p.stamp_ns, 3)), p.stamp_ns + 1000);
        assert_eq!(c.flags & command_flags::INTENT_STALE, 0);
        assert_ne!(c.flags & command_flags::ASSISTED, 0);
        assert_eq!(c.goal_id, 7);
        assert!((c.alpha - 0.6).abs() < 1e-12);
        assert!((c.velocity[0] - 0.04).abs() < 1e-9 && (c.velocity[1] - 0.12).abs() < 1e-9);
    }

    /// The default (agreement) arbitration runs in the blend step: a plan along the user's
    /// motion gets α_max, one the user keeps steering across is handed back.
    #[test]
    fn the_default_arbitration_hands_back_a_plan_the_user_does_not_follow() {
        let mut b = BlendStep::new(AssistConfig::default(), 5_000_000, 10_000_000);
        let set = GoalSet::from_positions(3, &[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
            .unwrap_or_else(|| panic!("two goals"));
        b.set_goals(&set);
        let along = |seq| Intent {
            planned_velocity: [0.2, 0.0, 0.0],
            ..intent(seq, pose(seq, 0.0).stamp_ns, set.version)
        };
        let mut alphas = Vec::new();
        for seq in 1..400u64 {
            let p = b.on_pose(&pose(seq, 0.002 * seq as f64));
            let i = if seq < 100 {
                along(seq)
            } else {
                intent(seq, p.stamp_ns, set.version)
            };
            alphas.push(b.command(&p, Some(&i), p.stamp_ns + 1000).alpha);
        }
        let full = AssistConfig::default().alpha_max;
        assert!((alphas[98] - full).abs() < 1e-12, "{}", alphas[98]);
        assert_eq!(
            alphas[398], 0.0,
            "a plan at 90° to the motion is handed back"
        );
    }

    #[test]
    fn a_burst_of_poses_does_not_make_an_absurd_speed() {
        let mut b = setup();
        b.on_pose(&pose(1, 0.0));
        let mut burst = pose(2, 0.001);
        burst.stamp_ns = pose(1, 0.0).stamp_ns + 1_000; // 1 µs after the previous one
        let p = b.on_pose(&burst);
        // 1 mm over a quarter period (2.5 ms), not over 1 µs.
        assert!(
            (p.user_velocity.x - 0.4).abs() < 1e-9,
            "{}",
            p.user_velocity.x
        );
        assert!(p.user_velocity.length() <= AssistConfig::default().speed_limit);
    }

    #[test]
    fn tracking_lost_holds_and_restarts_the_differences() {
        let mut b = setup();
        b.on_pose(&pose(1, 0.0));
        b.on_pose(&pose(2, 0.001));
        let lost = HandPose {
            flags: hand_pose_flags::TRACKING_LOST,
            ..pose(3, 0.5)
        };
        let p = b.on_pose(&lost);
        assert!(p.hold);
        let c = b.command(&p, Some(&intent(3, p.stamp_ns, 3)), p.stamp_ns);
        assert_eq!((c.velocity, c.alpha), ([0.0; 3], 0.0));
        assert_eq!(c.flags, command_flags::INTENT_STALE);
        // Re-acquired 0.3 m away: no velocity from the jump.
        let p = b.on_pose(&pose(4, 0.3));
        assert!(!p.hold);
        assert_eq!(p.user_velocity, DVec3::ZERO);
    }

    #[test]
    fn passes_the_user_through_when_the_intent_is_stale() {
        let mut b = setup();
        b.on_pose(&pose(1, 0.0));
        let p = b.on_pose(&pose(2, 0.001));
        for (i, now) in [
            (None, p.stamp_ns),
            (Some(intent(1, p.stamp_ns, 3)), p.stamp_ns), // answers another pose
            (Some(intent(2, p.stamp_ns, 2)), p.stamp_ns), // older goal set
            (
                Some(Intent {
                    count: 3,
                    ..intent(2, p.stamp_ns, 3)
                }),
                p.stamp_ns,
            ), // the right version but another number of goals
            (Some(intent(2, p.stamp_ns, 3)), p.stamp_ns + 6_000_000), // too old
        ] {
            let c = b.command(&p, i.as_ref(), now);
            assert_eq!(c.flags, command_flags::INTENT_STALE);
            assert_eq!(c.alpha, 0.0);
            assert_eq!(c.velocity, c.user_velocity);
            assert_eq!(c.goal_id, NONE);
        }
    }
}
