//! The four pipeline services over sockets, for the transport baselines. Each mirrors the
//! per-pose work of its iceoryx2 counterpart in `shared_intent::services` — validation,
//! sequence accounting, the same pure steps ([`InferStep`], [`BlendStep`], [`Arm`]),
//! the same stamps and latency records — but moves the `#[repr(C)]` messages as fixed-size
//! frames over a Unix domain or TCP socket and waits by blocking in the kernel.
//!
//! Topology as in shared memory: publish → infer and publish → blend (poses),
//! infer → blend (intents), blend → actuate (commands). A connection's first byte names
//! what it carries (`P` poses, `I` intents, `C` commands); a pose stream starts with the
//! goal set. End of stream is the stop signal, so each service drains what it was sent.
//! Not mirrored: actuate's RobotState, which no one reads in the benchmark.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{bail, Context};
use ipc_types::{command_flags, Command, GoalSet, HandPose, Intent, Limits, SeqTracker};
use serde::{Deserialize, Serialize};
use shared_intent::runtime::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};
use shared_intent::services::actuate::Arm;
use shared_intent::services::blend_step::{BlendStep, PendingPose};
use shared_intent::services::infer_step::InferStep;
use shared_intent::services::{defaults, predictor, PipelineConfig};

use crate::cpu::CpuTime;
use crate::framing::{read_frame, write_frame};
use crate::net::{connect, readable_now, wait_readable, Listener, Stream, Transport};
use crate::stats::{Lat, Pct};

const CONNECT_TIMEOUT: Duration = Duration::from_secs(20);

/// What a socket service reports when its input ends (one JSON line on stdout).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WorkerReport {
    pub role: String,
    /// This process's CPU time, start-up included (as for the iceoryx2 services).
    pub cpu: CpuTime,
    pub seconds: f64,
    pub sent: u64,
    pub received: u64,
    pub missing: u64,
    pub out_of_order: u64,
    pub invalid: u64,
    pub skipped: u64,
    pub stale: u64,
    pub latency: BTreeMap<String, Pct>,
}

impl WorkerReport {
    fn new(role: &str) -> Self {
        Self {
            role: role.into(),
            ..Self::default()
        }
    }

    fn seq(&mut self, s: &SeqTracker) {
        self.received = s.received;
        self.missing = s.missing;
        self.out_of_order = s.out_of_order;
    }

    fn finish(mut self, started: u64) -> anyhow::Result<()> {
        self.cpu = CpuTime::of_self();
        self.seconds = (monotonic_ns() - started) as f64 * 1e-9;
        let mut out = std::io::stdout().lock();
        writeln!(out, "report {}", serde_json::to_string(&self)?)?;
        out.flush()?;
        Ok(())
    }
}

fn announce(addr: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "listen {addr}")?;
    out.flush()?;
    Ok(())
}

fn open(t: Transport, addr: &str, tag: u8) -> anyhow::Result<Stream> {
    let mut s = connect(t, addr, CONNECT_TIMEOUT)?;
    s.write_all(&[tag])?;
    Ok(s)
}

fn accept_tagged(l: &Listener) -> anyhow::Result<(u8, Stream)> {
    let mut s = l.accept()?;
    let mut tag = [0u8];
    s.read_exact(&mut tag)
        .context("reading a connection's tag")?;
    Ok((tag[0], s))
}

fn read_goals(s: &mut Stream) -> anyhow::Result<GoalSet> {
    let set = read_frame::<GoalSet>(s)?.context("the pose stream ended before its goal set")?;
    set.validate(&Limits::default())
        .context("the publisher's goal set")?;
    Ok(set)
}

/// Entry point of a socket service process: `args` = role, transport, config file,
/// scratch directory, then the addresses it connects to.
pub fn worker_main(args: &[String]) -> anyhow::Result<()> {
    let [role, transport, config, dir, addrs @ ..] = args else {
        bail!("usage: ROLE TRANSPORT CONFIG DIR [ADDR...]");
    };
    let t = Transport::parse(transport)?;
    let cfg = PipelineConfig::load(Path::new(config))?;
    let dir = Path::new(dir);
    let addr = |i: usize| {
        addrs
            .get(i)
            .map(String::as_str)
            .with_context(|| format!("{role} needs {} address(es)", i + 1))
    };
    match role.as_str() {
        "publish" => publish(&cfg, t, addr(0)?, addr(1)?),
        "infer" => infer(&cfg, t, addr(0)?, dir),
        "blend" => blend(&cfg, t, addr(0)?, dir),
        "actuate" => actuate(&cfg, t, dir),
        _ => bail!("unknown role {role:?}"),
    }
}

fn publish(cfg: &PipelineConfig, t: Transport, infer: &str, blend: &str) -> anyhow::Result<()> {
    let mut source = defaults::simulated_user(cfg)?;
    let set = GoalSet::from_positions(monotonic_ns(), source.goals())
        .with_context(|| format!("the scene has more than {} goals", ipc_types::MAX_GOALS))?;
    set.validate(&Limits::default())?;
    let mut to_infer = open(t, infer, b'P')?;
    let mut to_blend = open(t, blend, b'P')?;
    write_frame(&mut to_infer, &set)?;
    write_frame(&mut to_blend, &set)?;
    tighten_timer_slack();
    let mut report = WorkerReport::new("publish");
    let period = cfg.period_ns();
    let start = monotonic_ns();
    let mut seq = 0u64;
    while cfg.publish.poses == 0 || seq < cfg.publish.poses {
        sleep_until_ns(start + seq * period);
        let Some(p) = source.next_pose() else { break };
        let pose = HandPose {
            seq,
            stamp_ns: monotonic_ns(),
            position: p.position,
            ..HandPose::default()
        };
        // Infer first: it is on the critical path; blend only needs the pose by the time
        // its intent comes back.
        write_frame(&mut to_infer, &pose).context("sending a pose to infer")?;
        write_frame(&mut to_blend, &pose).context("sending a pose to blend")?;
        report.sent += 1;
        seq += 1;
    }
    drop((to_infer, to_blend));
    report.finish(start)
}

fn infer(cfg: &PipelineConfig, t: Transport, blend: &str, dir: &Path) -> anyhow::Result<()> {
    let model = match &cfg.infer.model {
        Some(p) => shared_intent::behavior::Model::load(p)
            .with_context(|| format!("loading model {}", p.display()))?,
        None => defaults::model()?,
    };
    let gmr = Arc::new(model.gmr().clone());
    let (pred, code) = predictor::build(&cfg.infer, gmr.clone())?;
    let mut step = InferStep::new(
        pred,
        gmr,
        cfg.assist,
        cfg.infer.predictor.window,
        code,
        cfg.period_ns(),
    );
    let mut out = open(t, blend, b'I')?;
    let (listener, addr) = Listener::bind(t, dir, "infer")?;
    announce(&addr)?;
    let (_, mut poses) = accept_tagged(&listener)?;
    step.set_goals(&read_goals(&mut poses)?);
    let fd = poses.as_raw_fd();
    let limits = Limits::default();
    let mut report = WorkerReport::new("infer");
    let mut seq = SeqTracker::new();
    let mut pose_to_infer = Lat::new();
    let mut inference = Lat::new();
    let started = monotonic_ns();
    let mut open_stream = true;
    while open_stream {
        // Block in the kernel for the next pose, then take whatever else is queued.
        let mut next = read_frame::<HandPose>(&mut poses)?;
        open_stream = next.is_some();
        let mut newest: Option<HandPose> = None;
        let mut observed = 0u64;
        while let Some(pose) = next.take() {
            let now = monotonic_ns();
            if pose.validate(now, &limits).is_err() {
                report.invalid += 1;
            } else if seq.observe_stamped(pose.seq, pose.stamp_ns) != ipc_types::SeqVerdict::Stale {
                pose_to_infer.record(now - pose.stamp_ns.min(now));
                step.observe(&pose);
                newest = Some(pose);
                observed += 1;
            }
            if readable_now(fd)? {
                next = read_frame::<HandPose>(&mut poses)?;
                open_stream = next.is_some();
            }
        }
        if let Some(pose) = newest {
            let t0 = monotonic_ns();
            let mut intent = step.infer(&pose, observed > 1);
            inference.record(monotonic_ns() - t0);
            intent.sent_ns = monotonic_ns();
            write_frame(&mut out, &intent).context("sending an intent")?;
            report.sent += 1;
            report.skipped += observed - 1;
        }
    }
    report.seq(&seq);
    report
        .latency
        .insert("pose_to_infer".into(), pose_to_infer.summary());
    report
        .latency
        .insert("inference".into(), inference.summary());
    drop(out);
    report.finish(started)
}

fn emit(
    out: &mut Stream,
    step: &BlendStep,
    pending: &PendingPose,
    intent: Option<&Intent>,
    report: &mut WorkerReport,
) -> anyhow::Result<()> {
    let mut cmd = step.command(pending, intent, monotonic_ns());
    cmd.sent_ns = monotonic_ns();
    write_frame(out, &cmd).context("sending a command")?;
    report.sent += 1;
    if cmd.flags & command_flags::INTENT_STALE != 0 {
        report.stale += 1;
    }
    Ok(())
}

fn blend(cfg: &PipelineConfig, t: Transport, actuate: &str, dir: &Path) -> anyhow::Result<()> {
    let mut out = open(t, actuate, b'C')?;
    let (listener, addr) = Listener::bind(t, dir, "blend")?;
    announce(&addr)?;
    let mut poses = None;
    let mut intents = None;
    while poses.is_none() || intents.is_none() {
        match accept_tagged(&listener)? {
            (b'P', s) => poses = Some(s),
            (b'I', s) => intents = Some(s),
            (tag, _) => bail!("blend: unexpected connection tag {tag}"),
        }
    }
    let (Some(mut poses), Some(mut intents)) = (poses, intents) else {
        unreachable!("both accepted above")
    };
    let max_age_ns = cfg.blend.max_intent_age_us * 1000;
    let mut step = BlendStep::new(cfg.assist, max_age_ns, cfg.period_ns());
    step.set_goals(&read_goals(&mut poses)?);
    let limits = Limits::default();
    let mut report = WorkerReport::new("blend");
    let mut seq = SeqTracker::new();
    let mut infer_to_blend = Lat::new();
    let mut pending: Option<PendingPose> = None;
    let mut latest: Option<Intent> = None;
    // fds[0] intents, fds[1] poses; -1 once a stream has ended (ppoll skips it).
    let mut fds = [intents.as_raw_fd(), poses.as_raw_fd()];
    let mut ready = [false; 2];
    let started = monotonic_ns();
    let answered = |p: &Option<PendingPose>, l: &Option<Intent>| matches!((p, l), (Some(p), Some(i)) if i.seq == p.seq);
    while fds != [-1, -1] {
        let timeout = pending
            .map(|p| Duration::from_nanos(step.deadline_ns(&p).saturating_sub(monotonic_ns())));
        wait_readable(&fds, timeout, &mut ready)?;
        if ready[0] && fds[0] >= 0 {
            match read_frame::<Intent>(&mut intents)? {
                Some(i) => {
                    let now = monotonic_ns();
                    if i.validate(now, &limits).is_ok() {
                        infer_to_blend.record(now - i.sent_ns.min(now));
                        latest = Some(i);
                    } else {
                        report.invalid += 1;
                    }
                }
                None => fds[0] = -1,
            }
        }
        if answered(&pending, &latest) {
            if let Some(p) = pending.take() {
                emit(&mut out, &step, &p, latest.as_ref(), &mut report)?;
            }
        }
        if ready[1] && fds[1] >= 0 {
            match read_frame::<HandPose>(&mut poses)? {
                Some(pose) => {
                    let now = monotonic_ns();
                    if pose.validate(now, &limits).is_err() {
                        report.invalid += 1;
                    } else if seq.observe_stamped(pose.seq, pose.stamp_ns)
                        != ipc_types::SeqVerdict::Stale
                    {
                        if let Some(p) = pending.take() {
                            emit(&mut out, &step, &p, latest.as_ref(), &mut report)?;
                        }
                        pending = Some(step.on_pose(&pose));
                    }
                }
                None => fds[1] = -1,
            }
        }
        if answered(&pending, &latest) {
            if let Some(p) = pending.take() {
                emit(&mut out, &step, &p, latest.as_ref(), &mut report)?;
            }
        }
        if let Some(p) = pending {
            if monotonic_ns() > step.deadline_ns(&p) || fds == [-1, -1] {
                emit(&mut out, &step, &p, latest.as_ref(), &mut report)?;
                pending = None;
            }
        }
    }
    report.seq(&seq);
    report
        .latency
        .insert("infer_to_blend".into(), infer_to_blend.summary());
    drop(out);
    report.finish(started)
}

fn actuate(cfg: &PipelineConfig, t: Transport, dir: &Path) -> anyhow::Result<()> {
    let (listener, addr) = Listener::bind(t, dir, "actuate")?;
    announce(&addr)?;
    let (_, mut commands) = accept_tagged(&listener)?;
    let limits = Limits::default();
    let timeout_ns = cfg.actuate.command_timeout_ms * 1_000_000;
    let mut arm = Arm::new(cfg.actuate.start);
    let mut report = WorkerReport::new("actuate");
    let mut seq = SeqTracker::new();
    let mut e2e = Lat::new();
    let mut hop = Lat::new();
    let started = monotonic_ns();
    while let Some(cmd) = read_frame::<Command>(&mut commands)? {
        let now = monotonic_ns();
        if cmd.validate(now, &limits).is_err() {
            report.invalid += 1;
            continue;
        }
        e2e.record(now - cmd.stamp_ns.min(now));
        hop.record(now - cmd.sent_ns.min(now));
        if seq.observe_stamped(cmd.seq, cmd.stamp_ns) == ipc_types::SeqVerdict::Stale {
            continue;
        }
        arm.apply(cmd.velocity, now, timeout_ns);
        report.sent += 1;
    }
    std::hint::black_box(arm);
    report.seq(&seq);
    report.latency.insert("end_to_end".into(), e2e.summary());
    report
        .latency
        .insert("blend_to_actuate".into(), hop.summary());
    report.finish(started)
}
