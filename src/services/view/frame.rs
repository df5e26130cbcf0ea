//! What the view knows between frames, and the messages of one frame, as plain values
//! (no server, no transport), so the pairing of goals with probabilities and the counting
//! are unit-tested.

use std::collections::VecDeque;

use ipc_types::{command_flags, intent_flags, Command, GoalSet, Intent, ObstacleSet, NONE};
use serde::Serialize;

use super::scene::{Arrows, GoalView};

/// The latest of everything, and the recent paths.
#[derive(Debug, Clone)]
pub struct ViewState {
    pub goals: Vec<(u32, [f64; 3])>,
    pub goal_version: Option<u64>,
    /// The obstacles drawn: the watched pipeline's configured spheres until a set arrives
    /// on `PREFIX/obstacles`, then the newest set (as infer and actuate take them).
    pub obstacles: Vec<([f64; 3], f64)>,
    pub obstacle_version: Option<u64>,
    pub intent: Option<Intent>,
    pub command: Option<Command>,
    pub hand: Option<[f64; 3]>,
    pub robot: Option<[f64; 3]>,
    pub hand_path: VecDeque<[f64; 3]>,
    pub robot_path: VecDeque<[f64; 3]>,
    path_cap: usize,
    pub counts: Counts,
    last_command_seq: Option<u64>,
    last_intent_seq: Option<u64>,
}

/// What the view counted, from the messages it read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Counts {
    pub intents: u64,
    pub commands: u64,
    /// Gaps in the intents' seq (infer skipping poses on overrun shows here too).
    pub missing_intents: u64,
    /// Gaps in the commands' seq: blend answers every pose, so a gap is a lost pose or
    /// command, or a command the view itself read too late.
    pub missing_commands: u64,
    pub stale_commands: u64,
    pub assisted_commands: u64,
    pub safe_stops: u64,
}

/// The `/intent` message of a frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntentFrame {
    pub seq: u64,
    pub goal_set_version: u64,
    pub goal_ids: Vec<u32>,
    pub probabilities: Vec<f64>,
    pub best: Option<u32>,
    pub best_goal_id: Option<u32>,
    pub confidence: f64,
    pub alpha: Option<f64>,
    pub warming_up: bool,
    pub no_goals: bool,
}

/// How many seq numbers were skipped from `last` to `seq` (a restart or a repeat skips none).
fn gap(last: Option<u64>, seq: u64) -> u64 {
    match last {
        Some(l) if seq > l => seq - l - 1,
        _ => 0,
    }
}

impl ViewState {
    /// `path_cap`: points kept per path (one is added per frame).
    pub fn new(path_cap: usize) -> Self {
        Self {
            goals: Vec::new(),
            goal_version: None,
            obstacles: Vec::new(),
            obstacle_version: None,
            intent: None,
            command: None,
            hand: None,
            robot: None,
            hand_path: VecDeque::with_capacity(path_cap),
            robot_path: VecDeque::with_capacity(path_cap),
            path_cap: path_cap.max(2),
            counts: Counts::default(),
            last_command_seq: None,
            last_intent_seq: None,
        }
    }

    /// A new goal set; returns whether it differs from the last one.
    pub fn on_goals(&mut self, g: &GoalSet) -> bool {
        let n = (g.count as usize).min(g.ids.len());
        let goals: Vec<(u32, [f64; 3])> = g.ids[..n]
            .iter()
            .copied()
            .zip(g.valid_positions().iter().copied())
            .collect();
        let changed = self.goal_version != Some(g.version) || goals != self.goals;
        self.goals = goals;
        self.goal_version = Some(g.version);
        changed
    }

    /// A new obstacle set; returns whether it differs from the one drawn.
    pub fn on_obstacles(&mut self, o: &ObstacleSet) -> bool {
        let spheres: Vec<([f64; 3], f64)> = o.spheres().collect();
        let changed = self.obstacle_version != Some(o.version) || spheres != self.obstacles;
        self.obstacles = spheres;
        self.obstacle_version = Some(o.version);
        changed
    }

    pub fn on_intent(&mut self, i: &Intent) {
        self.counts.intents += 1;
        self.counts.missing_intents += gap(self.last_intent_seq, i.seq);
        self.last_intent_seq = Some(i.seq);
        self.intent = Some(*i);
    }

    /// A command; returns whether its intent-stale flag differs from the previous command's.
    pub fn on_command(&mut self, c: &Command) -> bool {
        self.counts.commands += 1;
        self.counts.missing_commands += gap(self.last_command_seq, c.seq);
        self.last_command_seq = Some(c.seq);
        let stale = c.flags & command_flags::INTENT_STALE != 0;
        if stale {
            self.counts.stale_commands += 1;
        }
        if c.flags & command_flags::ASSISTED != 0 {
            self.counts.assisted_commands += 1;
        }
        let was = self
            .command
            .is_some_and(|p| p.flags & command_flags::INTENT_STALE != 0);
        self.command = Some(*c);
        was != stale
    }

    /// Adds the current hand and robot positions to their paths (once per frame, so a
    /// path covers a fixed time whatever the pipeline's rate).
    pub fn sample_paths(&mut self) {
        for (at, path) in [
            (self.hand, &mut self.hand_path),
            (self.robot, &mut self.robot_path),
        ] {
            if let Some(p) = at {
                if path.len() == self.path_cap {
                    path.pop_front();
                }
                path.push_back(p);
            }
        }
    }

    /// The latest intent, when it is about the current goal set (same version and count):
    /// only then do its probabilities belong to the drawn goals.
    fn current_intent(&self) -> Option<&Intent> {
        self.intent.as_ref().filter(|i| {
            Some(i.goal_set_version) == self.goal_version && i.count as usize == self.goals.len()
        })
    }

    /// The goals with their probabilities from the current intent.
    pub fn goal_views(&self) -> Vec<GoalView> {
        let intent = self.current_intent();
        self.goals
            .iter()
            .enumerate()
            .map(|(k, &(id, position))| GoalView {
                id,
                position,
                probability: intent.map(|i| i.probabilities[k]),
                best: intent.is_some_and(|i| i.best as usize == k),
            })
            .collect()
    }

    /// The command's three velocities.
    pub fn arrows(&self) -> Option<Arrows> {
        self.command.map(|c| Arrows {
            blended: c.velocity,
            user: c.user_velocity,
            planned: c.planned_velocity,
        })
    }

    /// The `/intent` message of this frame, once an intent arrived.
    pub fn intent_frame(&self) -> Option<IntentFrame> {
        let i = self.intent.as_ref()?;
        let n = (i.count as usize).min(i.probabilities.len());
        let best = (i.best != NONE && (i.best as usize) < n).then_some(i.best);
        let on_current = self.current_intent().is_some();
        let goal_ids: Vec<u32> = if on_current {
            self.goals.iter().map(|g| g.0).collect()
        } else {
            Vec::new()
        };
        Some(IntentFrame {
            seq: i.seq,
            goal_set_version: i.goal_set_version,
            best_goal_id: best.and_then(|b| goal_ids.get(b as usize).copied()),
            goal_ids,
            probabilities: i.probabilities[..n].to_vec(),
            best,
            confidence: i.confidence,
            alpha: self.command.map(|c| c.alpha),
            warming_up: i.flags & intent_flags::WARMING_UP != 0,
            no_goals: i.flags & intent_flags::NO_GOALS != 0,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goal_set(version: u64, n: usize) -> GoalSet {
        let ps: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 0.0]).collect();
        GoalSet::from_positions(version, &ps).unwrap()
    }

    fn intent(seq: u64, version: u64, ps: &[f64], best: u32) -> Intent {
        let mut i = Intent {
            seq,
            goal_set_version: version,
            count: ps.len() as u32,
            best,
            ..Intent::default()
        };
        i.probabilities[..ps.len()].copy_from_slice(ps);
        i
    }

    #[test]
    fn probabilities_belong_to_the_goal_set_they_were_computed_on() {
        let mut s = ViewState::new(10);
        assert!(s.on_goals(&goal_set(1, 2)));
        assert!(!s.on_goals(&goal_set(1, 2)));
        s.on_intent(&intent(5, 1, &[0.25, 0.75], 1));
        let g = s.goal_views();
        assert_eq!(g[1].probability, Some(0.75));
        assert!(g[1].best && !g[0].best);
        let f = s.intent_frame().unwrap();
        assert_eq!(f.best_goal_id, Some(1));
        assert_eq!(f.goal_ids, [0, 1]);
        // A new goal set: the old intent no longer speaks of these goals.
        assert!(s.on_goals(&goal_set(2, 3)));
        assert!(s.goal_views().iter().all(|g| g.probability.is_none()));
        let f = s.intent_frame().unwrap();
        assert_eq!(f.best_goal_id, None);
        assert_eq!(f.probabilities, [0.25, 0.75]);
    }

    #[test]
    fn counts_gaps_and_flags() {
        let mut s = ViewState::new(10);
        let c = |seq, flags| Command {
            seq,
            flags,
            ..Command::default()
        };
        assert!(!s.on_command(&c(0, 0)));
        assert!(s.on_command(&c(3, command_flags::INTENT_STALE)));
        assert!(!s.on_command(&c(4, command_flags::INTENT_STALE)));
        assert!(s.on_command(&c(5, command_flags::ASSISTED)));
        // A restart counts no gap.
        s.on_command(&c(0, 0));
        let k = s.counts;
        assert_eq!(
            (
                k.commands,
                k.missing_commands,
                k.stale_commands,
                k.assisted_commands
            ),
            (5, 2, 2, 1)
        );
    }

    #[test]
    fn paths_keep_the_latest_points() {
        let mut s = ViewState::new(3);
        s.sample_paths();
        assert!(s.hand_path.is_empty());
        for k in 0..5 {
            s.hand = Some([k as f64, 0.0, 0.0]);
            s.sample_paths();
        }
        let xs: Vec<f64> = s.hand_path.iter().map(|p| p[0]).collect();
        assert_eq!(xs, [2.0, 3.0, 4.0]);
        assert!(s.robot_path.is_empty());
    }
}
