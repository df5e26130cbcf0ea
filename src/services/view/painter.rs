//! The pictures of the pipeline, built in one place for the live view and for a recording
//! (`log --mcap`): the painter is told every message either reads and, when asked, hands
//! back the messages of the Foxglove channels — the `/scene` update, the `/intent` frame,
//! the `/field` when due, the `/stats` of the last second and the `/log` lines. It owns no
//! server and no file and reads no clock: the caller gives every time, so the live view
//! stamps frames as it sends them and a recording with the pipeline's own stamps, and the
//! two look the same in Foxglove.
//!
//! Times: all `*_ns` arguments are CLOCK_MONOTONIC (the pipeline's clock); the Foxglove
//! timestamps are those plus the offset to the epoch the painter was made with, the same
//! offset a recording's ROS 2 channels use, so both line up on one time line.

use std::collections::BTreeMap;

use foxglove::schemas::{log::Level, Log, SceneUpdate, Timestamp};
use ipc_types::{
    command_flags, Command, GoalSet, HandPose, Intent, JointState, ObstacleSet, RobotState,
};

pub use super::arm::ArmOptions;
use super::arm::ArmView;
use super::frame::ViewState;
use super::scene::{self, SceneInput};
use super::stats::{Stats, Window};
use crate::runtime::report::ServiceReport;

/// How often `/stats` is due, ns.
pub const STATS_PERIOD_NS: u64 = 1_000_000_000;

/// What the pictures are drawn with.
#[derive(Debug, Clone)]
pub struct PainterOptions {
    /// The pipeline's prefix, in the log lines' name.
    pub prefix: String,
    /// Frames per second (`/scene`, `/intent`).
    pub rate_hz: f64,
    /// Seconds of hand and robot path drawn.
    pub path_seconds: f64,
    /// The model infer runs and the speed limit its plan is bounded by, for `/field`
    /// (`None`: no field drawn).
    pub field: Option<(crate::behavior::Gmr, f64)>,
    pub arm: ArmOptions,
    /// The watched pipeline's configured obstacles `(centre, radius)`, drawn until a set
    /// arrives on `PREFIX/obstacles`.
    pub obstacles: Vec<([f64; 3], f64)>,
}

/// Which channels someone listens to (the live view builds nothing nobody receives).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Want {
    pub scene: bool,
    pub intent: bool,
    /// `/field` even if the goals did not change (a client just subscribed).
    pub field_again: bool,
    /// Anyone receives `/field` at all.
    pub field: bool,
}

impl Want {
    /// Everything (a recording).
    pub const ALL: Want = Want {
        scene: true,
        intent: true,
        field_again: false,
        field: true,
    };
}

/// The messages of one frame.
#[derive(Debug, Default)]
pub struct Frame {
    /// The scene: goals that left the set deleted, then everything drawn, by id.
    pub scene: Option<SceneUpdate>,
    /// The `/intent` message, JSON.
    pub intent: Option<Vec<u8>>,
    /// The field, when the goal set changed (or it was asked again).
    pub field: Option<SceneUpdate>,
    /// The frame's time, ns since the epoch (every message above is stamped with it).
    pub epoch_ns: u64,
}

/// The painter (see the module's doc).
pub struct Painter {
    opts: PainterOptions,
    offset_ns: i64,
    state: ViewState,
    arm: ArmView,
    /// Goal ids on the scene now, to delete those a new goal set no longer has.
    drawn_goals: Vec<u32>,
    /// Obstacles on the scene now (`obstacle/0..n`), to delete those a new set lacks.
    drawn_obstacles: usize,
    /// The goals the field was last drawn for.
    field_goals: Vec<(u32, [f64; 3])>,
    windows: [Window; 2],
    refused_seen: u64,
    issues_seen: BTreeMap<String, u64>,
    notes: Vec<Log>,
    period_ns: u64,
    started_ns: Option<u64>,
    next_frame_ns: u64,
    next_stats_ns: u64,
    at_stats: (u64, u64, u64),
    frames: u64,
}

impl Painter {
    /// `offset_ns`: epoch − monotonic (`runtime::clock::offset_ns`, read once).
    pub fn new(opts: PainterOptions, offset_ns: i64) -> Self {
        let period_ns = (1e9 / opts.rate_hz).round().max(1.0) as u64;
        let path_cap = (opts.path_seconds * opts.rate_hz).ceil().max(2.0) as usize;
        let mut state = ViewState::new(path_cap);
        state.obstacles.clone_from(&opts.obstacles);
        Self {
            offset_ns,
            state,
            arm: ArmView::new(opts.arm),
            drawn_goals: Vec::new(),
            drawn_obstacles: 0,
            field_goals: Vec::new(),
            windows: [
                Window::new("pose_to_intent_sent"),
                Window::new("pose_to_command_sent"),
            ],
            refused_seen: 0,
            issues_seen: BTreeMap::new(),
            notes: Vec::new(),
            period_ns,
            started_ns: None,
            next_frame_ns: 0,
            next_stats_ns: 0,
            at_stats: (0, 0, 0),
            frames: 0,
            opts,
        }
    }

    /// A pipeline time as ns since the epoch.
    pub fn epoch_ns(&self, mono_ns: u64) -> u64 {
        (mono_ns as i64 + self.offset_ns).max(0) as u64
    }

    fn timestamp(&self, mono_ns: u64) -> Timestamp {
        let ns = self.epoch_ns(mono_ns);
        Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
    }

    /// The time the painting starts (the first frame is due then, stats a period later).
    pub fn start(&mut self, now_ns: u64) {
        self.started_ns = Some(now_ns);
        self.next_frame_ns = now_ns;
        self.next_stats_ns = now_ns + STATS_PERIOD_NS;
        self.at_stats = (
            self.state.counts.intents,
            self.state.counts.commands,
            now_ns,
        );
    }

    fn started(&mut self, now_ns: u64) -> u64 {
        match self.started_ns {
            Some(s) => s,
            None => {
                self.start(now_ns);
                now_ns
            }
        }
    }

    /// When the next frame is due (a live view sleeps until then).
    pub fn next_frame_ns(&self) -> u64 {
        self.next_frame_ns
    }

    /// Whether a frame is due at `now_ns`; if so the one after is scheduled, on schedule
    /// rather than drifting: a late frame does not push the later ones back, and a long
    /// stall does not cause a burst.
    pub fn frame_due(&mut self, now_ns: u64) -> bool {
        self.started(now_ns);
        if now_ns < self.next_frame_ns {
            return false;
        }
        self.next_frame_ns += self.period_ns;
        if self.next_frame_ns < now_ns {
            self.next_frame_ns = now_ns + self.period_ns;
        }
        true
    }

    /// Whether `/stats` is due at `now_ns` (once a period).
    pub fn stats_due(&mut self, now_ns: u64) -> bool {
        self.started(now_ns);
        if now_ns < self.next_stats_ns {
            return false;
        }
        self.next_stats_ns = now_ns + STATS_PERIOD_NS;
        true
    }

    fn note(&mut self, now_ns: u64, level: Level, message: String) {
        let log = Log {
            timestamp: Some(self.timestamp(now_ns)),
            level: level as i32,
            message,
            name: format!("{}/view", self.opts.prefix),
            file: String::new(),
            line: 0,
        };
        self.notes.push(log);
    }

    /// The `/log` lines since the last call.
    pub fn take_notes(&mut self) -> Vec<Log> {
        std::mem::take(&mut self.notes)
    }

    pub fn on_goals(&mut self, g: &GoalSet, now_ns: u64) {
        if self.state.on_goals(g) {
            let n = self.state.goals.len();
            self.note(
                now_ns,
                Level::Info,
                format!("goal set version {} with {n} goals", g.version),
            );
        }
    }

    pub fn on_obstacles(&mut self, o: &ObstacleSet, now_ns: u64) {
        if self.state.on_obstacles(o) {
            let n = self.state.obstacles.len();
            self.note(
                now_ns,
                Level::Info,
                format!("obstacle set version {} with {n} spheres", o.version),
            );
        }
    }

    pub fn on_pose(&mut self, p: &HandPose) {
        self.state.hand = Some(p.position);
    }

    pub fn on_intent(&mut self, i: &Intent) {
        self.windows[0].record(i.stamp_ns, i.sent_ns);
        self.state.on_intent(i);
    }

    /// A command; a log line when it changes between stale and fresh intents.
    pub fn on_command(&mut self, c: &Command) {
        self.windows[1].record(c.stamp_ns, c.sent_ns);
        if !self.state.on_command(c) {
            return;
        }
        if c.flags & command_flags::INTENT_STALE != 0 {
            self.note(
                c.stamp_ns,
                Level::Warning,
                format!(
                    "seq {}: no fresh intent, blend passes the user through (α = 0)",
                    c.seq
                ),
            );
        } else {
            self.note(
                c.stamp_ns,
                Level::Info,
                format!("seq {}: intents fresh again", c.seq),
            );
        }
    }

    pub fn on_state(&mut self, s: &RobotState) {
        self.state.robot = Some(s.position);
        self.arm.on_state(s);
    }

    /// The arm's joints (see [`ArmView::on_joints`]).
    pub fn on_joints(&mut self, j: &JointState) {
        if let Some(line) = self.arm.on_joints(j) {
            self.note(j.stamp_ns, Level::Warning, line);
        }
    }

    /// A silence of the command topic longer than the actuator's timeout.
    pub fn on_safe_stop(&mut self, now_ns: u64, command_timeout_ms: u64) {
        self.state.counts.safe_stops += 1;
        self.note(
            now_ns,
            Level::Warning,
            format!(
                "no command for {command_timeout_ms} ms: the actuator holds the arm (safe stop)"
            ),
        );
    }

    /// A log line per kind of input the reader's validation refused since the last call
    /// (the counts come from the runner, which refuses before the stage sees a message).
    pub fn on_report(&mut self, report: &ServiceReport, now_ns: u64) {
        if report.invalid == self.refused_seen {
            return;
        }
        let new = report.invalid - self.refused_seen;
        self.refused_seen = report.invalid;
        let kinds: Vec<String> = report
            .issues
            .iter()
            .filter_map(|(k, &n)| {
                let before = self.issues_seen.get(k).copied().unwrap_or(0);
                (n > before).then(|| format!("{k} ×{}", n - before))
            })
            .collect();
        self.issues_seen = report.issues.clone();
        let message = format!(
            "refused {new} input message(s) on {} ({}); first refused: {}",
            self.opts.prefix,
            kinds.join(", "),
            report.first_invalid.as_deref().unwrap_or("?")
        );
        self.note(now_ns, Level::Warning, message);
    }

    /// The frame at `now_ns`: adds a point to the paths and builds what `want` asks for.
    pub fn frame(&mut self, now_ns: u64, want: Want) -> Frame {
        self.state.sample_paths();
        self.frames += 1;
        let epoch_ns = self.epoch_ns(now_ns);
        let mut frame = Frame {
            epoch_ns,
            ..Frame::default()
        };
        // The field: when the goal set changed, and again when asked.
        if want.field_again || self.field_goals != self.state.goals {
            if let Some((gmr, limit)) = self.opts.field.as_ref() {
                if want.field && !self.state.goals.is_empty() {
                    frame.field = Some(super::field::build(
                        gmr,
                        *limit,
                        &self.state.goals,
                        epoch_ns,
                    ));
                }
            }
            self.field_goals.clone_from(&self.state.goals);
        }
        if want.intent {
            // Serialising plain numbers cannot fail; a failure would lose one frame only.
            frame.intent = self
                .state
                .intent_frame()
                .and_then(|f| serde_json::to_vec(&f).ok());
        }
        if !want.scene {
            return frame;
        }
        let goals = self.state.goal_views();
        let ids: Vec<u32> = goals.iter().map(|g| g.id).collect();
        let mut deletions = Vec::new();
        if ids != self.drawn_goals {
            deletions = self
                .drawn_goals
                .iter()
                .filter(|id| !ids.contains(id))
                .map(|id| format!("goal/{id}"))
                .collect();
            self.drawn_goals = ids;
        }
        let obstacles = self.state.obstacles.len();
        deletions.extend((obstacles..self.drawn_obstacles).map(|i| format!("obstacle/{i}")));
        self.drawn_obstacles = obstacles;
        let hand_path: Vec<[f64; 3]> = self.state.hand_path.iter().copied().collect();
        let robot_path: Vec<[f64; 3]> = self.state.robot_path.iter().copied().collect();
        let arm = self.arm.points();
        let mut update = scene::build(&SceneInput {
            time_ns: epoch_ns,
            goals: &goals,
            hand: self.state.hand,
            hand_path: &hand_path,
            robot: self.arm.robot_drawn(self.state.robot),
            robot_path: &robot_path,
            arrows: self.state.arrows(),
            intent_seq: self.state.intent.map(|i| i.seq),
            arm: arm.as_deref(),
            obstacles: &self.state.obstacles,
        });
        update.deletions = scene::deletions_for(deletions, epoch_ns).deletions;
        frame.scene = Some(update);
        frame
    }

    /// The `/stats` message at `now_ns`, JSON: counts, rates and latencies since the last.
    pub fn stats(&mut self, now_ns: u64, refused: u64, clients: Option<usize>) -> Option<Vec<u8>> {
        let started = self.started(now_ns);
        let (intents, commands, at) = self.at_stats;
        let dt = (now_ns.saturating_sub(at)) as f64 * 1e-9;
        let dt = dt.max(1e-9);
        let counts = self.state.counts;
        self.at_stats = (counts.intents, counts.commands, now_ns);
        let latency_us = self
            .windows
            .iter_mut()
            .map(|w| (w.name, w.take()))
            .collect();
        let stats = Stats {
            elapsed_s: now_ns.saturating_sub(started) as f64 * 1e-9,
            counts,
            intent_rate_hz: (counts.intents - intents) as f64 / dt,
            command_rate_hz: (counts.commands - commands) as f64 / dt,
            refused,
            clients,
            frames: self.frames,
            latency_us,
            prefix: &self.opts.prefix,
        };
        serde_json::to_vec(&stats).ok()
    }

    /// Frames built so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }
}

#[cfg(test)]
mod tests {
    use super::super::arm::tests::joints;
    use super::*;
    use shared_intent_core::arm::{JOINTS, PANDA};

    fn painter(centre: Option<[f64; 3]>) -> Painter {
        Painter::new(
            PainterOptions {
                prefix: "p".into(),
                rate_hz: 10.0,
                path_seconds: 1.0,
                field: None,
                arm: ArmOptions {
                    centre,
                    ..ArmOptions::default()
                },
                obstacles: vec![([0.1, 0.0, 0.0], 0.05)],
            },
            1_000,
        )
    }

    #[test]
    fn frames_are_due_at_the_rate_without_bursts() {
        let mut p = painter(None);
        let ms = 1_000_000;
        assert!(p.frame_due(0));
        assert!(!p.frame_due(50 * ms));
        assert!(p.frame_due(100 * ms));
        // A stall of a second: one frame, then on schedule from there.
        assert!(p.frame_due(1_150 * ms));
        assert!(!p.frame_due(1_200 * ms));
        assert!(p.frame_due(1_250 * ms));
        assert!(!p.stats_due(999 * ms));
        assert!(p.stats_due(1_000 * ms));
        assert!(!p.stats_due(1_500 * ms));
        assert_eq!(p.epoch_ns(5), 1_005);
    }

    #[test]
    fn the_scene_draws_the_arm_ending_at_the_robot_drawn() {
        let centre = [0.1, -0.2, 0.3];
        let mut p = painter(Some(centre));
        p.on_state(&RobotState {
            seq: 1,
            position: centre,
            ..RobotState::default()
        });
        p.on_joints(&joints(1, PANDA.home));
        // The next command's robot state before its joint state: the robot drawn is the
        // one the arm's joints are of.
        p.on_state(&RobotState {
            seq: 2,
            position: [0.11, -0.2, 0.3],
            ..RobotState::default()
        });
        let s = p.frame(0, Want::ALL).scene.expect("a scene");
        let arm = s.entities.iter().find(|e| e.id == "arm").expect("arm");
        let points = &arm.lines[0].points;
        assert_eq!(points.len(), JOINTS + 3);
        let robot = s.entities.iter().find(|e| e.id == "robot").expect("robot");
        let at = robot.cubes[0].pose.unwrap().position.unwrap();
        let tip = &points[points.len() - 1];
        for (a, b) in [(tip.x, at.x), (tip.y, at.y), (tip.z, at.z)] {
            assert!((a - b).abs() < 1e-12, "{tip:?} vs {at:?}");
        }
        // Another arm's joint state: one log line, and the Panda's drawing stays.
        let mut j = joints(3, PANDA.home);
        j.count = 6;
        p.on_joints(&j);
        p.on_joints(&j);
        assert_eq!(p.take_notes().len(), 1);
        assert!(p
            .frame(1, Want::ALL)
            .scene
            .is_some_and(|s| s.entities.iter().any(|e| e.id == "arm")));
    }

    #[test]
    fn a_new_goal_set_deletes_the_old_goals_in_the_same_update() {
        let mut p = painter(None);
        let g = |v, n: usize| {
            let ps: Vec<[f64; 3]> = (0..n).map(|i| [i as f64, 0.0, 0.0]).collect();
            GoalSet::from_positions(v, &ps).unwrap()
        };
        p.on_goals(&g(1, 3), 0);
        let first = p.frame(0, Want::ALL);
        assert!(first.scene.unwrap().deletions.is_empty());
        p.on_goals(&g(2, 1), 0);
        let s = p.frame(1, Want::ALL).scene.unwrap();
        let gone: Vec<&str> = s.deletions.iter().map(|d| d.id.as_str()).collect();
        assert_eq!(gone, ["goal/1", "goal/2"]);
        assert_eq!(p.take_notes().len(), 2, "a log line per goal set");
    }

    #[test]
    fn the_configured_obstacles_show_until_a_set_from_the_topic_replaces_them() {
        let mut p = painter(None);
        let ids = |s: &SceneUpdate| -> Vec<String> {
            s.entities
                .iter()
                .filter(|e| e.id.starts_with("obstacle/"))
                .map(|e| e.id.clone())
                .collect()
        };
        let first = p.frame(0, Want::ALL).scene.unwrap();
        assert_eq!(ids(&first), ["obstacle/0"]);
        let set = |v, spheres: &[([f64; 3], f64)]| ObstacleSet::from_spheres(v, spheres).unwrap();
        p.on_obstacles(&set(1, &[([0.0; 3], 0.02), ([0.2, 0.0, 0.0], 0.03)]), 0);
        let two = p.frame(1, Want::ALL).scene.unwrap();
        assert_eq!(ids(&two), ["obstacle/0", "obstacle/1"]);
        assert!(two.deletions.is_empty());
        // A repeat changes nothing and logs nothing; an empty set deletes both.
        p.on_obstacles(&set(1, &[([0.0; 3], 0.02), ([0.2, 0.0, 0.0], 0.03)]), 0);
        p.on_obstacles(&set(2, &[]), 0);
        let none = p.frame(2, Want::ALL).scene.unwrap();
        assert!(ids(&none).is_empty());
        let gone: Vec<&str> = none.deletions.iter().map(|d| d.id.as_str()).collect();
        assert_eq!(gone, ["obstacle/0", "obstacle/1"]);
        assert_eq!(p.take_notes().len(), 2, "a log line per new set");
    }
}
