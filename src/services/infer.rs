//! The `infer` service: hand poses (and the goal set) in, one [`Intent`] per pose out. On
//! overrun it observes every queued pose but infers only on the newest.

use ipc_types::{GoalSet, HandPose, Intent, IssueKind, Limits, SeqTracker, Topic};

use super::bad_input::BadInput;
use super::clock::monotonic_ns;
use super::config::PipelineConfig;
use super::goal_input::receive_goal_sets;
use super::infer_step::InferStep;
use super::latency::StageLatency;
use super::ports::Ports;
use super::report::ServiceReport;
use super::shutdown;
use super::wait::Waiter;

/// Runs until a termination signal, then drains its input and returns the report.
pub fn run(cfg: &PipelineConfig, mut step: InferStep) -> anyhow::Result<ServiceReport> {
    let scheduling = super::scheduling::settle(cfg, "infer");
    let ports = Ports::new(&cfg.prefix, "infer", cfg.queue_depth)?;
    let mut waiter = Waiter::new(&scheduling.wait, cfg.period_ns());
    let poses =
        ports.subscriber::<HandPose>(Topic::HandPose, Waiter::needs_listener(waiter.mode()))?;
    let goals = ports.subscriber::<GoalSet>(Topic::Goals, false)?;
    let intents = ports.publisher::<Intent>(Topic::Intent)?;
    let limits = Limits::default();
    let mut report = ServiceReport::new("infer");
    report.scheduling = scheduling.describe();
    let mut bad = BadInput::new("infer");
    let mut seq = SeqTracker::new();
    let mut pose_to_infer = StageLatency::new(cfg.budgets.pose_to_infer);
    let mut inference = StageLatency::new(cfg.budgets.inference);
    let started = monotonic_ns();

    loop {
        let stopping = shutdown::requested();
        receive_goal_sets(&goals, &limits, &mut bad, &mut report, &mut step)?;
        let mut newest: Option<HandPose> = None;
        let mut observed = 0u64;
        while let Some(pose) = poses.receive()? {
            let now = monotonic_ns();
            if let Err(e) = pose.validate(now, &limits) {
                bad.refuse(&mut report, &e, now);
                continue;
            }
            let verdict = seq.observe_stamped(pose.seq, pose.stamp_ns);
            if !bad.seq(verdict, "HandPose", pose.seq, now) {
                continue;
            }
            pose_to_infer.record(now - pose.stamp_ns.min(now));
            waiter.on_arrival(pose.seq, pose.stamp_ns, now);
            if pose.flags & ipc_types::hand_pose_flags::TRACKING_LOST != 0 {
                // A stale position says nothing about the intent; blend holds the arm.
                let detail = format_args!("seq {}", pose.seq);
                bad.note(IssueKind::TrackingLost, "HandPose", &detail, now);
                step.tracking_lost();
                continue;
            }
            step.observe(&pose);
            if step.at_rest() {
                let detail = format_args!("seq {}", pose.seq);
                bad.note(IssueKind::AtRest, "HandPose", &detail, now);
            }
            newest = Some(pose);
            observed += 1;
        }
        match newest {
            Some(pose) => {
                let t0 = monotonic_ns();
                let mut intent = step.infer(&pose, observed > 1);
                let t1 = monotonic_ns();
                inference.record(t1 - t0);
                intent.sent_ns = monotonic_ns();
                intents.send(intent)?;
                report.sent += 1;
                report.skipped += observed - 1;
                poses.drain_events();
            }
            None if stopping => break,
            None => {
                bad.poll(monotonic_ns());
                waiter.idle(&poses, None)?
            }
        }
    }

    bad.finish(&mut report, monotonic_ns());
    report.received = seq.received;
    report.missing = seq.missing;
    report.out_of_order = seq.out_of_order;
    report.first_seq = None;
    report.last_seq = seq.last();
    report
        .latency
        .insert("pose_to_infer".into(), pose_to_infer.summary());
    report
        .latency
        .insert("inference".into(), inference.summary());
    report.wait = waiter.stats();
    report.seconds = (monotonic_ns() - started) as f64 * 1e-9;
    Ok(report)
}
