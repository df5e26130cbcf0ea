//! The `publish` service: the goal set once (history 1), then one [`HandPose`] per period
//! from a [`PoseSource`], stamped with CLOCK_MONOTONIC just before it is sent.

use std::time::Duration;

use anyhow::bail;
use ipc_types::{Command, GoalSet, HandPose, Intent, Topic};

use super::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};
use super::config::PipelineConfig;
use super::ports::{Out, Ports};
use super::report::ServiceReport;
use super::shutdown;
use super::source::PoseSource;

/// How many readers each topic the pipeline needs has: hand poses two (infer, blend),
/// intents and commands one each.
#[derive(Debug, Clone, Copy)]
pub struct Readers {
    poses: usize,
    intents: usize,
    commands: usize,
}

impl std::fmt::Display for Readers {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "hand_pose readers {}/2, intent readers {}/1, command readers {}/1",
            self.poses, self.intents, self.commands
        )
    }
}

/// How waiting for the readers ended.
pub enum ReaderWait {
    Ready,
    Stopped,
    TimedOut(Readers),
}

/// Waits until infer, blend and actuate subscribe (or `timeout`, or a termination signal),
/// so no pose is published into the void at start-up. Each caller says what the outcome
/// means to its user.
pub fn wait_for_readers(
    ports: &Ports,
    goals: &Out<GoalSet>,
    timeout: Duration,
) -> anyhow::Result<ReaderWait> {
    let until = monotonic_ns() + timeout.as_nanos() as u64;
    loop {
        goals.update_connections()?;
        let readers = Readers {
            poses: ports.subscribers_of::<HandPose>(Topic::HandPose)?,
            intents: ports.subscribers_of::<Intent>(Topic::Intent)?,
            commands: ports.subscribers_of::<Command>(Topic::Command)?,
        };
        if readers.poses >= 2 && readers.intents >= 1 && readers.commands >= 1 {
            return Ok(ReaderWait::Ready);
        }
        if shutdown::requested() {
            return Ok(ReaderWait::Stopped);
        }
        if monotonic_ns() > until {
            return Ok(ReaderWait::TimedOut(readers));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Publishes until the source ends, `cfg.publish.poses` were sent, or a termination signal.
pub fn run(cfg: &PipelineConfig, source: &mut dyn PoseSource) -> anyhow::Result<ServiceReport> {
    let scheduling = super::scheduling::settle(cfg, "publish");
    let ports = Ports::new(&cfg.prefix, "publish", cfg.queue_depth)?;
    let goals_out = ports.publisher::<GoalSet>(Topic::Goals)?;
    let poses = ports.publisher::<HandPose>(Topic::HandPose)?;
    let Some(set) = GoalSet::from_positions(monotonic_ns(), source.goals()) else {
        bail!(
            "the scene has {} goals, at most {} are allowed",
            source.goals().len(),
            ipc_types::MAX_GOALS
        );
    };
    set.validate(&ipc_types::Limits::default())?;
    goals_out.send(set)?;
    if cfg.publish.wait_for_readers_s > 0.0 {
        let timeout = Duration::from_secs_f64(cfg.publish.wait_for_readers_s);
        match wait_for_readers(&ports, &goals_out, timeout)? {
            ReaderWait::Ready => {}
            ReaderWait::Stopped => bail!("stopped while waiting for the other services"),
            ReaderWait::TimedOut(readers) => {
                bail!("the other services did not connect within {timeout:?} ({readers})")
            }
        }
    }
    tighten_timer_slack();
    let mut report = ServiceReport::new("publish");
    report.scheduling = scheduling.describe();
    report.reserve_goals();
    let period = cfg.period_ns();
    let start = monotonic_ns();
    let mut seq = 0u64;
    let mut source_knows_goals = false;
    while !shutdown::requested() && (cfg.publish.poses == 0 || seq < cfg.publish.poses) {
        sleep_until_ns(start + seq * period);
        let Some(p) = source.next_pose() else { break };
        if seq == 0 {
            source_knows_goals = p.true_goal.is_some();
        }
        let pose = HandPose {
            seq,
            stamp_ns: monotonic_ns(),
            position: p.position,
            ..HandPose::default()
        };
        poses.send(pose)?;
        // Late joiners get the goal set (history 1) as soon as they connect.
        goals_out.update_connections()?;
        if source_knows_goals {
            let id = p.true_goal.map_or(ipc_types::NONE, |g| {
                set.ids[g as usize % ipc_types::MAX_GOALS]
            });
            report.note_goal(seq, id);
        }
        report.first_seq.get_or_insert(seq);
        report.last_seq = Some(seq);
        report.sent += 1;
        seq += 1;
    }
    report.seconds = (monotonic_ns() - start) as f64 * 1e-9;
    Ok(report)
}
