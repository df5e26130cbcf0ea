//! The `actuate` service: a simulated arm that integrates the commanded velocity u*,
//! publishes its state, records the end-to-end latency (pose capture → command received)
//! and stops safely (zero velocity, flag safe stop) when commands stop arriving.

use std::io::Write;
use std::time::Duration;

use anyhow::Context;
use ipc_types::{command_flags, Command, IssueKind, Limits, RobotState, SeqTracker, Topic};

use super::bad_input::BadInput;
use super::clock::monotonic_ns;
use super::config::PipelineConfig;
use super::hdr_log::HdrIntervalLog;
use super::latency::StageLatency;
use super::ports::{Out, Ports};
use super::report::ServiceReport;
use super::shutdown;
use super::wait::Waiter;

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
    fn create(path: &std::path::Path) -> anyhow::Result<Self> {
        let f = std::fs::File::create(path)
            .with_context(|| format!("cannot create command log {}", path.display()))?;
        let mut file = std::io::BufWriter::new(f);
        writeln!(
            file,
            "seq,stamp_ns,received_ns,vx,vy,vz,ux,uy,uz,px,py,pz,alpha,goal_id,flags,x,y,z"
        )?;
        Ok(Self { file })
    }

    fn row(&mut self, c: &Command, received_ns: u64, arm: &Arm) -> anyhow::Result<()> {
        let [vx, vy, vz] = c.velocity;
        let [ux, uy, uz] = c.user_velocity;
        let [px, py, pz] = c.planned_velocity;
        let [x, y, z] = arm.position;
        writeln!(
            self.file,
            "{},{},{received_ns},{vx},{vy},{vz},{ux},{uy},{uz},{px},{py},{pz},{},{},{},{x},{y},{z}",
            c.seq, c.stamp_ns, c.alpha, c.goal_id as i64, c.flags
        )
        .context("writing the command log")
    }
}

fn publish_state(out: &Out<RobotState>, seq: u64, arm: &Arm) -> anyhow::Result<()> {
    out.send(RobotState {
        seq,
        stamp_ns: monotonic_ns(),
        position: arm.position,
        velocity: arm.velocity,
    })?;
    Ok(())
}

/// |velocity| of `cmd` when it exceeds `limit` (with a relative tolerance for the rounding
/// of blend's own clamping), else `None`.
pub fn over_speed_limit(cmd: &Command, limit: f64) -> Option<f64> {
    let speed = cmd.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
    (speed > limit * (1.0 + 1e-9)).then_some(speed)
}

/// Runs until a termination signal, then drains its input and returns the report.
pub fn run(cfg: &PipelineConfig) -> anyhow::Result<ServiceReport> {
    let scheduling = super::scheduling::settle(cfg, "actuate");
    let ports = Ports::new(&cfg.prefix, "actuate", cfg.queue_depth)?;
    let mut waiter = Waiter::new(&scheduling.wait, cfg.period_ns());
    let commands =
        ports.subscriber::<Command>(Topic::Command, Waiter::needs_listener(waiter.mode()))?;
    let states = ports.publisher::<RobotState>(Topic::RobotState)?;
    let mut log = cfg.actuate.log.as_deref().map(Log::create).transpose()?;
    let mut hdr = cfg
        .actuate
        .hdr_log
        .as_deref()
        .map(|p| HdrIntervalLog::create(p, "end_to_end", Duration::from_secs(1), monotonic_ns()))
        .transpose()?;
    let limits = Limits::default();
    let timeout_ns = cfg.actuate.command_timeout_ms * 1_000_000;
    let mut arm = Arm::new(cfg.actuate.start);
    let mut report = ServiceReport::new("actuate");
    report.scheduling = scheduling.describe();
    let mut bad = BadInput::new("actuate");
    let speed_limit = cfg.assist.speed_limit;
    report.reserve_goals();
    let mut seq = SeqTracker::new();
    let mut e2e = StageLatency::new(cfg.budgets.end_to_end);
    let mut hop = StageLatency::new(cfg.budgets.blend_to_actuate);
    let mut last_command_ns: Option<u64> = None;
    let mut stopped = true;
    let mut last_seq = 0u64;
    let started = monotonic_ns();
    publish_state(&states, 0, &arm)?;
    // While holding, the state is republished at this interval so late readers see it.
    let mut last_state_ns = started;

    loop {
        let stopping = shutdown::requested();
        let mut progress = false;
        while let Some(cmd) = commands.receive()? {
            let now = monotonic_ns();
            progress = true;
            if let Err(e) = cmd.validate(now, &limits) {
                bad.refuse(&mut report, &e, now);
                continue;
            }
            if let Some(speed) = over_speed_limit(&cmd, speed_limit) {
                // Within the plausibility bounds but not what blend ever sends: a rogue
                // writer or a misconfigured blender. The arm never moves faster.
                let detail = format_args!(
                    "seq {}: |velocity| = {speed} m/s above assist.speed_limit = {speed_limit} m/s",
                    cmd.seq
                );
                bad.note(IssueKind::SpeedLimit, "Command", &detail, now);
                report.note_invalid(detail);
                continue;
            }
            let verdict = seq.observe_stamped(cmd.seq, cmd.stamp_ns);
            if !bad.seq(verdict, "Command", cmd.seq, now) {
                continue;
            }
            e2e.record(now - cmd.stamp_ns.min(now));
            if let Some(h) = hdr.as_mut() {
                h.record(now - cmd.stamp_ns.min(now), now)?;
            }
            hop.record(now - cmd.sent_ns.min(now));
            waiter.on_arrival(cmd.seq, cmd.stamp_ns, now);
            report.first_seq.get_or_insert(cmd.seq);
            report.note_goal(cmd.seq, cmd.goal_id);
            if cmd.flags & command_flags::ASSISTED != 0 {
                report.assisted += 1;
            }
            arm.apply(cmd.velocity, now, timeout_ns);
            publish_state(&states, cmd.seq, &arm)?;
            last_state_ns = now;
            report.sent += 1;
            if let Some(l) = log.as_mut() {
                l.row(&cmd, now, &arm)?;
            }
            last_command_ns = Some(now);
            last_seq = cmd.seq;
            stopped = false;
        }
        let now = monotonic_ns();
        if let Some(last) = last_command_ns {
            if !stopped && now > last + timeout_ns {
                // Commands stopped: hold position.
                arm.apply([0.0; 3], now, timeout_ns);
                stopped = true;
                report.safe_stops += 1;
                publish_state(&states, last_seq, &arm)?;
                last_state_ns = now;
                report.sent += 1;
                if let Some(l) = log.as_mut() {
                    let stop = Command {
                        seq: last_seq,
                        stamp_ns: now,
                        sent_ns: now,
                        flags: command_flags::SAFE_STOP,
                        ..Command::default()
                    };
                    l.row(&stop, now, &arm)?;
                }
            }
        }
        if stopped && now > last_state_ns + timeout_ns {
            publish_state(&states, last_seq, &arm)?;
            last_state_ns = now;
        }
        if progress {
            commands.drain_events();
            continue;
        }
        if stopping {
            break;
        }
        bad.poll(now);
        let deadline = if stopped {
            last_state_ns + timeout_ns + 1
        } else {
            last_command_ns.map_or(now + timeout_ns, |l| l + timeout_ns + 1)
        };
        waiter.idle(&commands, Some(deadline))?;
    }

    if let Some(l) = log.as_mut() {
        l.file.flush().context("flushing the command log")?;
    }
    if let Some(h) = hdr {
        h.finish(monotonic_ns())?;
    }
    bad.finish(&mut report, monotonic_ns());
    report.received = seq.received;
    report.missing = seq.missing;
    report.out_of_order = seq.out_of_order;
    report.last_seq = seq.last();
    report.final_position = Some(arm.position);
    report.latency.insert("end_to_end".into(), e2e.summary());
    report
        .latency
        .insert("blend_to_actuate".into(), hop.summary());
    report.wait = waiter.stats();
    report.seconds = (monotonic_ns() - started) as f64 * 1e-9;
    Ok(report)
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
