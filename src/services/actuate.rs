//! The `actuate` stage: the robot ([`super::robot::Robot`]: a point, or the Panda within its
//! limits) follows the commanded velocity u*; the stage publishes its state (and an arm's
//! joints), records the end-to-end latency (pose capture → command received) and stops
//! safely when commands stop arriving: the command timeout is a declared deadline of its
//! input, and the stop is one the robot can do (the arm decelerates within its acceleration
//! and jerk limits, republishing its state as it goes).

use std::io::Write;
use std::time::Duration;

use ipc_types::{command_flags, Command, IssueKind, RobotState, Topic};

use super::robot::Robot;

use super::config::PipelineConfig;
use crate::runtime::clock::monotonic_ns;
use crate::runtime::hdr_log::HdrIntervalLog;
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Since, Stage, StageError, WaitFor};

struct Log {
    file: std::io::BufWriter<std::fs::File>,
}

impl Log {
    fn create(path: &std::path::Path) -> Result<Self, StageError> {
        let what = || format!("cannot create command log {}", path.display());
        let f = std::fs::File::create(path).map_err(|e| StageError::io(what(), e))?;
        let mut file = std::io::BufWriter::new(f);
        writeln!(
            file,
            "seq,stamp_ns,received_ns,vx,vy,vz,ux,uy,uz,px,py,pz,alpha,goal_id,flags,x,y,z"
        )
        .map_err(|e| StageError::io(what(), e))?;
        Ok(Self { file })
    }

    fn row(&mut self, c: &Command, received_ns: u64, robot: &Robot) -> Result<(), StageError> {
        let [vx, vy, vz] = c.velocity;
        let [ux, uy, uz] = c.user_velocity;
        let [px, py, pz] = c.planned_velocity;
        let [x, y, z] = robot.position();
        writeln!(
            self.file,
            "{},{},{received_ns},{vx},{vy},{vz},{ux},{uy},{uz},{px},{py},{pz},{},{},{},{x},{y},{z}",
            c.seq, c.stamp_ns, c.alpha, c.goal_id as i64, c.flags
        )
        .map_err(|e| StageError::io("writing the command log", e))
    }
}

/// |velocity| of `cmd` when it exceeds `limit` (with a relative tolerance for the rounding
/// of blend's own clamping), else `None`.
pub fn over_speed_limit(cmd: &Command, limit: f64) -> Option<f64> {
    let speed = cmd.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
    (speed > limit * (1.0 + 1e-9)).then_some(speed)
}

const COMMANDS: usize = 0;
/// With the fixture on, the obstacles on `PREFIX/obstacles` (a side input after the
/// commands: a new set holds from the next command on).
const OBSTACLES: usize = 1;
const STATE: usize = 0;
const JOINTS: usize = 1;

/// While an arm stops, its state is republished this often, ns.
const STOP_STATE_PERIOD_NS: u64 = 10_000_000;

/// actuate's own figures in its report ([`ServiceReport::figures`]).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ActuateFigures {
    /// Commands executed that the blend had assisted.
    pub assisted: u64,
    /// Safe stops entered (commands missing, or too old, for the timeout).
    pub safe_stops: u64,
    /// Commands refused because their pose was older than the command timeout when they
    /// reached the actuator (a pipeline or a host that stalled that long).
    pub expired: u64,
    /// Where the robot ended.
    pub final_position: Option<[f64; 3]>,
    /// The robot's tracking, limits, workspace clips and stops.
    pub robot: Option<super::robot_report::RobotReport>,
}

/// The actuator stage: the robot, its logs and the safe-stop policy.
pub struct ActuateStage {
    robot: Robot,
    figures: ActuateFigures,
    log: Option<Log>,
    hdr: Option<HdrIntervalLog>,
    budgets: super::config::Budgets,
    speed_limit: f64,
    timeout_ns: u64,
    last_seq: u64,
    last_state_ns: u64,
    /// `None` with the fixture off: the robot then ignores obstacles.
    obstacles: Option<super::obstacle_input::ObstacleInput>,
}

impl ActuateStage {
    /// Opens the configured logs.
    pub fn new(cfg: &PipelineConfig) -> Result<Self, StageError> {
        let log = cfg.actuate.log.as_deref().map(Log::create).transpose()?;
        let hdr = cfg
            .actuate
            .hdr_log
            .as_deref()
            .map(|p| {
                HdrIntervalLog::create(p, "end_to_end", Duration::from_secs(1), monotonic_ns())
                    .map_err(|e| StageError::Refused(e.to_string()))
            })
            .transpose()?;
        let mut robot = Robot::new(&cfg.actuate).map_err(|e| StageError::Refused(e.to_string()))?;
        if cfg.obstacles.fixture {
            let obstacles = cfg
                .obstacles
                .build()
                .map_err(|e| StageError::Refused(format!("obstacles: {e}")))?;
            robot = robot.with_obstacles(obstacles);
        }
        Ok(Self {
            robot,
            figures: ActuateFigures::default(),
            log,
            hdr,
            budgets: cfg.budgets,
            speed_limit: cfg.assist.speed_limit,
            timeout_ns: cfg.actuate.command_timeout_ms * 1_000_000,
            last_seq: 0,
            last_state_ns: 0,
            obstacles: cfg
                .obstacles
                .fixture
                .then(|| super::obstacle_input::ObstacleInput::new(cfg.obstacles.margin)),
        })
    }

    fn publish_state(&mut self, seq: u64, ctx: &mut Ctx) {
        let stamp_ns = monotonic_ns();
        ctx.send(
            STATE,
            Msg::State(RobotState {
                seq,
                stamp_ns,
                position: self.robot.position(),
                velocity: self.robot.velocity(),
            }),
        );
        if let Some(j) = self.robot.joint_state(seq, stamp_ns) {
            ctx.send(JOINTS, Msg::Joints(j));
        }
        self.last_state_ns = ctx.now_ns;
    }

    /// Begins a safe stop (unless the robot already holds) and logs it.
    fn safe_stop(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        if self.robot.stopped() {
            return Ok(());
        }
        let now = ctx.now_ns;
        self.robot.begin_stop(now, self.timeout_ns);
        self.figures.safe_stops += 1;
        self.publish_state(self.last_seq, ctx);
        if let Some(l) = self.log.as_mut() {
            let stop = Command {
                seq: self.last_seq,
                stamp_ns: now,
                sent_ns: now,
                flags: command_flags::SAFE_STOP,
                ..Command::default()
            };
            l.row(&stop, now, &self.robot)?;
        }
        Ok(())
    }

    fn on_command(&mut self, cmd: &Command, ctx: &mut Ctx) -> Result<(), StageError> {
        let now = ctx.now_ns;
        if let Some(h) = self.hdr.as_mut() {
            h.record(now - cmd.stamp_ns.min(now), now)
                .map_err(|e| StageError::Refused(e.to_string()))?;
        }
        // A command older than the timeout is not executed: it answers where the hand was
        // that long ago. It counts as none, so the robot stops as on a silence; fresh
        // commands then resume it. The deadline alone cannot see this: a pipeline that lags
        // past the timeout still delivers commands on time for the deadline to reset.
        let age = now.saturating_sub(cmd.stamp_ns);
        if age > self.timeout_ns {
            self.figures.expired += 1;
            if self.figures.expired == 1 {
                eprintln!(
                    "actuate: seq {}: command refused, its pose is {:.1} ms old (command_timeout_ms {}); further ones are counted in the report",
                    cmd.seq,
                    age as f64 * 1e-6,
                    self.timeout_ns / 1_000_000
                );
            }
            return self.safe_stop(ctx);
        }
        ctx.report.first_seq.get_or_insert(cmd.seq);
        ctx.report.note_goal(cmd.seq, cmd.goal_id);
        if cmd.flags & command_flags::ASSISTED != 0 {
            self.figures.assisted += 1;
        }
        let first_clip = self.robot.report_clips() == 0;
        if let Some(clip) = self.robot.command(cmd.velocity, now, self.timeout_ns) {
            if first_clip {
                eprintln!(
                    "actuate: seq {}: command clipped at the workspace box ({}); further clips are counted in the report",
                    cmd.seq,
                    clip.describe()
                );
            }
        }
        self.publish_state(cmd.seq, ctx);
        if let Some(l) = self.log.as_mut() {
            l.row(cmd, now, &self.robot)?;
        }
        self.last_seq = cmd.seq;
        Ok(())
    }
}

impl Stage for ActuateStage {
    fn role(&self) -> &'static str {
        "actuate"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        let mut inputs = vec![InputSpec::main(Topic::Command)
            .with_latency("end_to_end", Since::Capture, self.budgets.end_to_end)
            .with_latency(
                "blend_to_actuate",
                Since::Sent,
                self.budgets.blend_to_actuate,
            )
            .with_deadline(self.timeout_ns)];
        if self.obstacles.is_some() {
            inputs.push(InputSpec::side(Topic::Obstacles));
        }
        inputs
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        let state = OutputSpec::main(Topic::RobotState);
        match self.robot.kind() {
            super::config::RobotKind::Point => vec![state],
            _ => vec![state, OutputSpec::side(Topic::JointState)],
        }
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.publish_state(0, ctx);
        Ok(())
    }

    fn screen(&mut self, _input: usize, msg: &Msg, ctx: &mut Ctx) -> bool {
        let Msg::Command(cmd) = msg else { return true };
        match over_speed_limit(cmd, self.speed_limit) {
            None => true,
            Some(speed) => {
                // Within the plausibility bounds but not what blend ever sends: a rogue
                // writer or a misconfigured blender. The arm never moves faster.
                let detail = format_args!(
                    "seq {}: |velocity| = {speed} m/s above assist.speed_limit = {} m/s",
                    cmd.seq, self.speed_limit
                );
                ctx.refuse(IssueKind::SpeedLimit, "Command", &detail);
                false
            }
        }
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (COMMANDS, Msg::Command(cmd)) => self.on_command(cmd, ctx),
            (OBSTACLES, Msg::Obstacles(set)) => {
                if let Some(o) = self.obstacles.as_mut().and_then(|i| i.accept(set, ctx)) {
                    self.robot.set_obstacles(o);
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    /// Commands stopped: hold position.
    fn on_deadline(&mut self, _input: usize, ctx: &mut Ctx) -> Result<(), StageError> {
        self.safe_stop(ctx)
    }

    /// While an arm stops, its state is republished every 10 ms until standstill; while
    /// holding, once per timeout so late readers see it.
    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        if self.robot.stopping() {
            if ctx.now_ns >= self.last_state_ns + STOP_STATE_PERIOD_NS {
                self.robot.advance(ctx.now_ns, self.timeout_ns);
                self.publish_state(self.last_seq, ctx);
            }
        } else if self.robot.stopped() && ctx.now_ns > self.last_state_ns + self.timeout_ns {
            self.publish_state(self.last_seq, ctx);
        }
        Ok(false)
    }

    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        let w = WaitFor::input(COMMANDS);
        if self.robot.stopping() {
            w.until(self.last_state_ns + STOP_STATE_PERIOD_NS)
        } else if self.robot.stopped() {
            w.until(self.last_state_ns + self.timeout_ns + 1)
        } else {
            w
        }
    }

    fn finish(&mut self, report: &mut ServiceReport) -> Result<(), StageError> {
        if let Some(l) = self.log.as_mut() {
            l.file
                .flush()
                .map_err(|e| StageError::io("flushing the command log", e))?;
        }
        if let Some(h) = self.hdr.take() {
            h.finish(monotonic_ns())
                .map_err(|e| StageError::Refused(e.to_string()))?;
        }
        self.robot.advance(monotonic_ns(), self.timeout_ns);
        let robot = self.robot.report();
        report.summary += &robot.table();
        self.figures.final_position = Some(self.robot.position());
        self.figures.robot = Some(robot);
        report.set_figures(&self.figures)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commands_above_the_speed_limit_are_caught() {
        let mut c = Command {
            velocity: [0.3, 0.4, 0.0],
            ..Command::default()
        };
        assert_eq!(over_speed_limit(&c, 0.5), None, "exactly at the limit");
        c.velocity[2] = 0.01;
        assert!(over_speed_limit(&c, 0.5).is_some_and(|s| s > 0.5));
        c.velocity = [f64::NAN; 3];
        assert_eq!(over_speed_limit(&c, 0.5), None, "NaN is validation's job");
    }
}

#[cfg(test)]
mod stage_tests {
    use super::*;
    use crate::runtime::stage::StepHarness;

    #[test]
    fn an_obstacle_set_from_the_topic_holds_the_next_command_and_an_empty_one_frees_it() {
        let cfg = PipelineConfig::default();
        let mut a = ActuateStage::new(&cfg).unwrap();
        assert_eq!(a.inputs()[OBSTACLES].topic, Topic::Obstacles);
        let mut h = StepHarness::new("actuate");
        h.at(0, |c| a.start(c)).unwrap();
        let start = a.robot.position();
        // A 3 cm ball 5 cm ahead along +x: the robot stands on its 2 cm margin, so every
        // push along +x is held back.
        let centre = [start[0] + 0.05, start[1], start[2]];
        let ball = ipc_types::ObstacleSet::from_spheres(1, &[(centre, 0.03)]).unwrap();
        h.at(5, |c| a.on_message(OBSTACLES, &Msg::Obstacles(ball), c))
            .unwrap();
        assert_eq!(h.noted(IssueKind::ObstaclesChanged), 1);
        // Each command stamped with its pose's time, a microsecond before it arrives.
        let push = |seq, t: u64| {
            Msg::Command(Command {
                seq,
                stamp_ns: t.saturating_sub(1_000),
                velocity: [0.2, 0.0, 0.0],
                ..Command::default()
            })
        };
        for (k, seq) in (1..20).enumerate() {
            let t = 10 + k as u64 * 10_000_000;
            h.at(t, |c| a.on_message(COMMANDS, &push(seq, t), c))
                .unwrap();
        }
        let x = a.robot.position()[0];
        assert!(x <= start[0] + 1e-9, "the robot went into the margin: {x}");
        let held = a.robot.report().obstacle_held_commands;
        assert!(held > 0, "the fixture never acted");
        let empty = ipc_types::ObstacleSet::from_spheres(2, &[]).unwrap();
        h.at(300_000_000, |c| {
            a.on_message(OBSTACLES, &Msg::Obstacles(empty), c)
        })
        .unwrap();
        for (k, seq) in (20..30).enumerate() {
            let t = 310_000_000 + k as u64 * 10_000_000;
            h.at(t, |c| a.on_message(COMMANDS, &push(seq, t), c))
                .unwrap();
        }
        assert!(
            a.robot.position()[0] > start[0] + 0.005,
            "an empty set should free it"
        );
    }

    #[test]
    fn commands_move_the_arm_and_silence_holds_it() {
        let cfg = PipelineConfig::default();
        let mut a = ActuateStage::new(&cfg).unwrap();
        let mut h = StepHarness::of(&a);
        h.at(0, |c| a.start(c)).unwrap();
        let cmd = Command {
            seq: 3,
            stamp_ns: 1,
            velocity: [0.1, 0.0, 0.0],
            ..Command::default()
        };
        let msg = Msg::Command(cmd);
        assert!(h.at(10, |c| a.screen(COMMANDS, &msg, c)));
        h.at(10, |c| a.on_message(COMMANDS, &msg, c)).unwrap();
        // Robot states: the one at start, and the one after the command.
        assert_eq!(h.report.sent, 2);
        h.at(10 + a.timeout_ns + 1, |c| a.on_deadline(COMMANDS, c))
            .unwrap();
        assert_eq!(a.figures.safe_stops, 1);
        assert_eq!(a.robot.velocity(), [0.0; 3]);
        let moved = a.robot.position()[0];
        assert!(moved > 0.0, "{moved}");
        // Held: a second deadline does nothing; the state is republished once per timeout.
        h.at(20 + a.timeout_ns, |c| a.on_deadline(COMMANDS, c))
            .unwrap();
        assert_eq!(a.figures.safe_stops, 1);
        let before = h.sent.len();
        h.at(20 + 3 * a.timeout_ns, |c| a.process(c)).unwrap();
        assert_eq!(h.sent.len(), before + 1);
    }

    #[test]
    fn a_command_older_than_the_timeout_is_not_executed_and_stops_the_robot() {
        let cfg = PipelineConfig::default();
        let mut a = ActuateStage::new(&cfg).unwrap();
        let mut h = StepHarness::new("actuate");
        h.at(0, |c| a.start(c)).unwrap();
        let command = |seq, stamp_ns| {
            Msg::Command(Command {
                seq,
                stamp_ns,
                velocity: [0.1, 0.0, 0.0],
                ..Command::default()
            })
        };
        let t = 1_000_000_000;
        h.at(t, |c| a.on_message(COMMANDS, &command(1, t - 1_000), c))
            .unwrap();
        assert_eq!(a.robot.velocity(), [0.1, 0.0, 0.0]);
        // Its pose a timeout and a nanosecond old: refused, and the robot stops.
        let late = t + 20_000_000;
        let stale = late - a.timeout_ns - 1;
        h.at(late, |c| a.on_message(COMMANDS, &command(2, stale), c))
            .unwrap();
        assert_eq!(a.figures.expired, 1);
        assert_eq!(a.figures.safe_stops, 1);
        assert_eq!(a.robot.velocity(), [0.0; 3]);
        assert!(a.robot.stopped());
        // Exactly a timeout old still counts as fresh; it resumes the robot.
        let next = late + 10_000_000;
        h.at(next, |c| {
            a.on_message(COMMANDS, &command(3, next - a.timeout_ns), c)
        })
        .unwrap();
        assert_eq!(a.figures.expired, 1);
        assert!(!a.robot.stopped());
        assert_eq!(a.robot.velocity(), [0.1, 0.0, 0.0]);
    }

    #[test]
    fn a_command_above_the_speed_limit_is_refused_by_name() {
        let cfg = PipelineConfig::default();
        let mut a = ActuateStage::new(&cfg).unwrap();
        let mut h = StepHarness::new("actuate");
        let msg = Msg::Command(Command {
            velocity: [10.0, 0.0, 0.0],
            ..Command::default()
        });
        assert!(!h.at(0, |c| a.screen(COMMANDS, &msg, c)));
        assert_eq!(h.report.invalid, 1);
        assert!(h
            .report
            .first_invalid
            .as_deref()
            .is_some_and(|r| r.contains("assist.speed_limit")));
        assert_eq!(h.noted(IssueKind::SpeedLimit), 1);
    }
}
