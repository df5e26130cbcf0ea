//! The four pipeline services over sockets, for the transport baselines: the very stages of
//! `shared_intent::services` (publish, infer, blend, actuate) on the very runner, over
//! [`SocketTransport`] instead of iceoryx2, so the comparison is like for like — same
//! validation, sequence accounting, policies (tracking lost, pending poses, holds), stamps
//! and latency records; only the carrier and its waiting (blocking in the kernel) differ.
//!
//! Topology as in shared memory: publish → infer and publish → blend (goal set, then poses),
//! infer → blend (intents), blend → actuate (commands). A connection's first byte names
//! what it carries (`P` poses, `I` intents, `C` commands). End of stream is the stop signal,
//! so each service drains what it was sent. Not carried: actuate's RobotState, which no one
//! reads in the benchmark.

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::Path;
use std::time::Duration;

use anyhow::{bail, Context};
use ipc_types::Topic;
use serde::{Deserialize, Serialize};
use shared_intent::runtime::report::ServiceReport;
use shared_intent::runtime::{run, run_source, RunOptions, Source, Stage, StopToken};
use shared_intent::services::actuate::ActuateStage;
use shared_intent::services::blend::{BlendFigures, BlendStage};
use shared_intent::services::infer::{InferFigures, InferStage};
use shared_intent::services::publish::PublishStage;
use shared_intent::services::{defaults, PipelineConfig};

use crate::cpu::CpuTime;
use crate::net::{connect, Listener, Stream, Transport};
use crate::socket_transport::SocketTransport;
use crate::stats::Pct;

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
    /// The runner's report in the benchmark's shape.
    fn of(r: &ServiceReport) -> anyhow::Result<Self> {
        let infer: InferFigures = r.figures()?;
        let blend: BlendFigures = r.figures()?;
        Ok(Self {
            role: r.role.clone(),
            cpu: CpuTime::of_self(),
            seconds: r.seconds,
            sent: r.sent,
            received: r.received,
            missing: r.missing,
            out_of_order: r.out_of_order,
            invalid: r.invalid,
            skipped: infer.skipped,
            stale: blend.stale,
            latency: r
                .latency
                .iter()
                .map(|(k, s)| {
                    let pct = Pct {
                        count: s.count,
                        p50: s.p50,
                        p99: s.p99,
                        p999: s.p999,
                        max: s.max,
                    };
                    (k.clone(), pct)
                })
                .collect(),
        })
    }

    fn print(&self) -> anyhow::Result<()> {
        let mut out = std::io::stdout().lock();
        writeln!(out, "report {}", serde_json::to_string(self)?)?;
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

/// Runs `stage` on `transport` with the configuration's wait settings forced to blocking
/// (a socket reader blocks in the kernel), prints its report.
fn serve<S: Stage>(
    cfg: &PipelineConfig,
    transport: &mut SocketTransport,
    stage: &mut S,
) -> anyhow::Result<()> {
    // The stream's end stops the run; no signal handling is needed.
    let report = run(transport, stage, &socket_options(cfg), &StopToken::new())?;
    WorkerReport::of(&report)?.print()
}

/// [`serve`] for the source (publish).
fn serve_source<S: Source>(
    cfg: &PipelineConfig,
    transport: &mut SocketTransport,
    source: &mut S,
) -> anyhow::Result<()> {
    let report = run_source(transport, source, &socket_options(cfg), &StopToken::new())?;
    WorkerReport::of(&report)?.print()
}

fn socket_options(cfg: &PipelineConfig) -> RunOptions {
    RunOptions::on_events(cfg.wait, cfg.period_ns(), "event (sockets)")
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
    let mut net = SocketTransport::new();
    match role.as_str() {
        "publish" => {
            let to_infer = net.connection(open(t, addr(0)?, b'P')?);
            let to_blend = net.connection(open(t, addr(1)?, b'P')?);
            // Infer first: it is on the critical path; blend only needs the pose by the
            // time its intent comes back.
            net.route_out(Topic::Goals, vec![to_infer, to_blend]);
            net.route_out(Topic::HandPose, vec![to_infer, to_blend]);
            let mut source = defaults::simulated_user(&cfg)?;
            let mut cfg = cfg.clone();
            cfg.publish.wait_for_readers_s = 0.0; // the connections are the readers
            serve_source(
                &cfg,
                &mut net,
                &mut PublishStage::new(&cfg, source.as_mut()),
            )
        }
        "infer" => {
            let mut stage = InferStage::from_config(&cfg)?;
            let out = net.connection(open(t, addr(0)?, b'I')?);
            net.route_out(Topic::Intent, vec![out]);
            let (listener, a) = Listener::bind(t, dir, "infer")?;
            announce(&a)?;
            let (_, poses) = accept_tagged(&listener)?;
            let poses = net.connection(poses);
            net.route_in(Topic::Goals, poses)?;
            net.route_in(Topic::HandPose, poses)?;
            serve(&cfg, &mut net, &mut stage)
        }
        "blend" => {
            let out = net.connection(open(t, addr(0)?, b'C')?);
            net.route_out(Topic::Command, vec![out]);
            let (listener, a) = Listener::bind(t, dir, "blend")?;
            announce(&a)?;
            let (mut poses, mut intents) = (None, None);
            while poses.is_none() || intents.is_none() {
                match accept_tagged(&listener)? {
                    (b'P', s) => poses = Some(net.connection(s)),
                    (b'I', s) => intents = Some(net.connection(s)),
                    (tag, _) => bail!("blend: unexpected connection tag {tag}"),
                }
            }
            let (Some(poses), Some(intents)) = (poses, intents) else {
                bail!("blend: the pose and intent streams did not both connect")
            };
            net.route_in(Topic::Goals, poses)?;
            net.route_in(Topic::HandPose, poses)?;
            net.route_in(Topic::Intent, intents)?;
            serve(&cfg, &mut net, &mut BlendStage::new(&cfg))
        }
        "actuate" => {
            let (listener, a) = Listener::bind(t, dir, "actuate")?;
            announce(&a)?;
            let (_, commands) = accept_tagged(&listener)?;
            let commands = net.connection(commands);
            net.route_in(Topic::Command, commands)?;
            serve(&cfg, &mut net, &mut ActuateStage::new(&cfg)?)
        }
        _ => bail!("unknown role {role:?}"),
    }
}
