//! The `actuate` stage: a simulated arm that integrates the commanded velocity u*,
//! publishes its state, records the end-to-end latency (pose capture → command received)
//! and stops safely (zero velocity, flag safe stop) when commands stop arriving: the command
//! timeout is a declared deadline of its input.

use std::io::Write;
use std::time::Duration;

use ipc_types::{command_flags, Command, IssueKind, RobotState, Topic};

use super::config::PipelineConfig;
use crate::runtime::clock::monotonic_ns;
use crate::runtime::hdr_log::HdrIntervalLog;
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, Since, Stage, StageError, WaitFor};

/// A point-mass arm following velocity commands (first-order, perfect tracking).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arm {
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    last_ns: Option<u64>,
}

impl Arm {
    pub fn new(position: [f64; 3]) -> Self {
        Self {
            position,
            velocity: [0.0; 3],
            last_ns: None,
        }
    }

    /// Moves with the current velocity up to `now_ns` (at most `max_dt_ns`, so a stall does
    /// not teleport the arm), then takes `velocity`.
    pub fn apply(&mut self, velocity: [f64; 3], now_ns: u64, max_dt_ns: u64) {
        if let Some(last) = self.last_ns {
            let dt = now_ns.saturating_sub(last).min(max_dt_ns) as f64 * 1e-9;
            for (p, v) in self.position.iter_mut().zip(self.velocity) {
                *p += v * dt;
            }
        }
        self.velocity = velocity;
        self.last_ns = Some(now_ns);
    }
}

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

    fn row(&mut self, c: &Command, received_ns: u64, arm: &Arm) -> Result<(), StageError> {
        let [vx, vy, vz] = c.velocity;
        let [ux, uy, uz] = c.user_velocity;
        let [px, py, pz] = c.planned_velocity;
        let [x, y, z] = arm.position;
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

/// The actuator stage: the arm, its logs and the safe-stop policy.
pub struct ActuateStage {
    arm: Arm,
    log: Option<Log>,
    hdr: Option<HdrIntervalLog>,
    budgets: super::config::Budgets,
    speed_limit: f64,
    timeout_ns: u64,
    /// Holding: no command within the timeout (or none yet).
    stopped: bool,
    last_seq: u64,
    last_state_ns: u64,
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
        Ok(Self {
            arm: Arm::new(cfg.actuate.start),
            log,
            hdr,
            budgets: cfg.budgets,
            speed_limit: cfg.assist.speed_limit,
            timeout_ns: cfg.actuate.command_timeout_ms * 1_000_000,
            stopped: true,
            last_seq: 0,
            last_state_ns: 0,
        })
    }

    fn publish_state(&mut self, seq: u64, ctx: &mut Ctx) {
        ctx.send(
            0,
            Msg::State(RobotState {
                seq,
                stamp_ns: monotonic_ns(),
                position: self.arm.position,
                velocity: self.arm.velocity,
            }),
        );
        self.last_state_ns = ctx.now_ns;
    }

    fn on_command(&mut self, cmd: &Command, ctx: &mut Ctx) -> Result<(), StageError> {
        let now = ctx.now_ns;
        if let Some(h) = self.hdr.as_mut() {
            h.record(now - cmd.stamp_ns.min(now), now)
                .map_err(|e| StageError::Refused(e.to_string()))?;
        }
        ctx.report.first_seq.get_or_insert(cmd.seq);
        ctx.report.note_goal(cmd.seq, cmd.goal_id);
        if cmd.flags & command_flags::ASSISTED != 0 {
            ctx.report.assisted += 1;
        }
        self.arm.apply(cmd.velocity, now, self.timeout_ns);
        self.publish_state(cmd.seq, ctx);
        ctx.report.sent += 1;
        if let Some(l) = self.log.as_mut() {
            l.row(cmd, now, &self.arm)?;
        }
        self.last_seq = cmd.seq;
        self.stopped = false;
        Ok(())
    }
}

impl Stage for ActuateStage {
    fn role(&self) -> &'static str {
        "actuate"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![InputSpec::main(Topic::Command)
            .with_latency("end_to_end", Since::Capture, self.budgets.end_to_end)
            .with_latency(
                "blend_to_actuate",
                Since::Sent,
                self.budgets.blend_to_actuate,
            )
            .with_deadline(self.timeout_ns)]
    }

    fn outputs(&self) -> Vec<Topic> {
        vec![Topic::RobotState]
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

    fn on_message(&mut self, _input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match msg {
            Msg::Command(cmd) => self.on_command(cmd, ctx),
            _ => Ok(()),
        }
    }

    /// Commands stopped: hold position.
    fn on_deadline(&mut self, _input: usize, ctx: &mut Ctx) -> Result<(), StageError> {
        if self.stopped {
            return Ok(());
        }
        let now = ctx.now_ns;
        self.arm.apply([0.0; 3], now, self.timeout_ns);
        self.stopped = true;
        ctx.report.safe_stops += 1;
        self.publish_state(self.last_seq, ctx);
        ctx.report.sent += 1;
        if let Some(l) = self.log.as_mut() {
            let stop = Command {
                seq: self.last_seq,
                stamp_ns: now,
                sent_ns: now,
                flags: command_flags::SAFE_STOP,
                ..Command::default()
            };
            l.row(&stop, now, &self.arm)?;
        }
        Ok(())
    }

    /// While holding, the state is republished once per timeout so late readers see it.
    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        if self.stopped && ctx.now_ns > self.last_state_ns + self.timeout_ns {
            self.publish_state(self.last_seq, ctx);
        }
        Ok(false)
    }

    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        let w = WaitFor::input(COMMANDS);
        if self.stopped {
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
        report.final_position = Some(self.arm.position);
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

    #[test]
    fn arm_integrates_and_caps_stalls() {
        let mut a = Arm::new([0.0; 3]);
        a.apply([1.0, 0.0, 0.0], 0, 100_000_000);
        a.apply([0.0, 2.0, 0.0], 10_000_000, 100_000_000);
        assert!((a.position[0] - 0.01).abs() < 1e-12);
        a.apply([0.0; 3], 10_000_000_000, 100_000_000); // 10 s stall counts as 0.1 s
        assert!((a.position[1] - 0.2).abs() < 1e-12);
        assert_eq!(a.velocity, [0.0; 3]);
    }
}
