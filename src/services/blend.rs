//! The `blend` service: hand poses and intents in, one [`Command`] per pose out. A pose is
//! answered as soon as its intent arrives, or passed through (intent stale) when the intent
//! does not come within the configured age or a newer pose supersedes it.

use ipc_types::{
    command_flags, Command, GoalSet, HandPose, Intent, IssueKind, Limits, SeqTracker, Topic,
};

use super::bad_input::BadInput;
use super::blend_step::{BlendStep, PendingPose};
use super::clock::monotonic_ns;
use super::config::PipelineConfig;
use super::goal_input::receive_goal_sets;
use super::latency::StageLatency;
use super::ports::{Out, Ports};
use super::report::ServiceReport;
use super::shutdown;
use super::wait::Waiter;

fn emit(
    out: &Out<Command>,
    step: &BlendStep,
    pending: &PendingPose,
    intent: Option<&Intent>,
    report: &mut ServiceReport,
) -> anyhow::Result<()> {
    let mut cmd = step.command(pending, intent, monotonic_ns());
    cmd.sent_ns = monotonic_ns();
    out.send(cmd)?;
    report.sent += 1;
    if cmd.flags & command_flags::INTENT_STALE != 0 {
        report.stale += 1;
    }
    if cmd.flags & command_flags::ASSISTED != 0 {
        report.assisted += 1;
    }
    Ok(())
}

/// Runs until a termination signal, then drains its inputs and returns the report.
pub fn run(cfg: &PipelineConfig) -> anyhow::Result<ServiceReport> {
    let scheduling = super::scheduling::settle(cfg, "blend");
    let ports = Ports::new(&cfg.prefix, "blend", cfg.queue_depth)?;
    let mut waiter = Waiter::new(&scheduling.wait, cfg.period_ns());
    let listen = Waiter::needs_listener(waiter.mode());
    let poses = ports.subscriber::<HandPose>(Topic::HandPose, listen)?;
    let mut pose_waiter = Waiter::new(&scheduling.wait, cfg.period_ns());
    // Without an intent for this long, infer is taken to be gone: poses pass through at
    // once instead of each waiting out its intent age, and blend sleeps on the poses.
    let infer_gone_ns = (20 * cfg.period_ns()).max(200_000_000);
    let mut last_intent_ns: Option<u64> = None;
    let intents = ports.subscriber::<Intent>(Topic::Intent, listen)?;
    let goals = ports.subscriber::<GoalSet>(Topic::Goals, false)?;
    let commands = ports.publisher::<Command>(Topic::Command)?;
    let limits = Limits::default();
    let max_age_ns = cfg.blend.max_intent_age_us * 1000;
    let mut step = BlendStep::new(cfg.assist, max_age_ns, cfg.period_ns());
    let mut report = ServiceReport::new("blend");
    report.scheduling = scheduling.describe();
    let mut bad = BadInput::new("blend");
    let mut seq = SeqTracker::new();
    let mut infer_to_blend = StageLatency::new(cfg.budgets.infer_to_blend);
    let mut pending: Option<PendingPose> = None;
    let mut latest: Option<Intent> = None;
    let started = monotonic_ns();

    loop {
        let stopping = shutdown::requested();
        let mut progress = false;
        receive_goal_sets(&goals, &limits, &mut bad, &mut report, &mut step)?;
        while let Some(i) = intents.receive()? {
            let now = monotonic_ns();
            match i.validate(now, &limits) {
                Ok(()) => {
                    infer_to_blend.record(now - i.sent_ns.min(now));
                    waiter.on_arrival(i.seq, i.stamp_ns, now);
                    last_intent_ns = Some(now);
                    let no_goals = step.goal_version().is_none()
                        || i.flags & ipc_types::intent_flags::NO_GOALS != 0;
                    if no_goals || step.matches_goals(&i) {
                        // (Without a goal set on either side nothing is blended: the pose
                        // passes through at once, as at start-up before the set arrives.)
                        latest = Some(i);
                    } else {
                        // Computed on another goal set: its indices and plan mean other
                        // goals. Never blended; the pose waits for a matching one.
                        let detail = format_args!(
                            "seq {} on goal set {} ({} goals), current {:?} ({} goals)",
                            i.seq,
                            i.goal_set_version,
                            i.count,
                            step.goal_version(),
                            step.goal_count()
                        );
                        bad.note(IssueKind::GoalSetMismatch, "Intent", &detail, now);
                    }
                }
                Err(e) => bad.refuse(&mut report, &e, now),
            }
            progress = true;
        }
        // Answer the pending pose if its intent is in; then take new poses, superseding.
        loop {
            if let Some(p) = pending {
                if latest.is_some_and(|i| i.seq == p.seq) {
                    emit(&commands, &step, &p, latest.as_ref(), &mut report)?;
                    pending = None;
                    progress = true;
                }
            }
            let Some(pose) = poses.receive()? else { break };
            progress = true;
            let now = monotonic_ns();
            if let Err(e) = pose.validate(now, &limits) {
                bad.refuse(&mut report, &e, now);
                continue;
            }
            let verdict = seq.observe_stamped(pose.seq, pose.stamp_ns);
            if !bad.seq(verdict, "HandPose", pose.seq, now) {
                continue;
            }
            pose_waiter.on_arrival(pose.seq, pose.stamp_ns, now);
            if pose.flags & ipc_types::hand_pose_flags::TRACKING_LOST != 0 {
                let detail = format_args!("seq {}", pose.seq);
                bad.note(IssueKind::TrackingLost, "HandPose", &detail, now);
            }
            if let Some(p) = pending.take() {
                emit(&commands, &step, &p, latest.as_ref(), &mut report)?;
            }
            let p = step.on_pose(&pose);
            if p.hold {
                // Nothing to wait for: the arm holds whatever infer says.
                emit(&commands, &step, &p, None, &mut report)?;
            } else {
                pending = Some(p);
            }
        }
        let now = monotonic_ns();
        let infer_alive = last_intent_ns.is_some_and(|t| now < t + infer_gone_ns);
        if let Some(p) = pending {
            if !infer_alive || now > step.deadline_ns(&p) {
                emit(&commands, &step, &p, latest.as_ref(), &mut report)?;
                pending = None;
                progress = true;
            }
        }
        if progress {
            intents.drain_events();
            poses.drain_events();
            continue;
        }
        if stopping {
            if let Some(p) = pending.take() {
                emit(&commands, &step, &p, latest.as_ref(), &mut report)?;
            }
            break;
        }
        bad.poll(now);
        if infer_alive {
            // Without a pending pose, look again after one intent age at the latest, so
            // poses are answered even when the intents stop.
            let deadline = match pending {
                Some(p) => step.deadline_ns(&p),
                None => now + max_age_ns,
            };
            waiter.idle(&intents, Some(deadline))?;
        } else {
            // Infer is gone (or not there yet): the next pose is what to wait for.
            pose_waiter.idle(&poses, Some(now + max_age_ns))?;
        }
    }

    bad.finish(&mut report, monotonic_ns());
    report.received = seq.received;
    report.missing = seq.missing;
    report.out_of_order = seq.out_of_order;
    report.last_seq = seq.last();
    report
        .latency
        .insert("infer_to_blend".into(), infer_to_blend.summary());
    report.wait = waiter.stats();
    report.seconds = (monotonic_ns() - started) as f64 * 1e-9;
    Ok(report)
}
