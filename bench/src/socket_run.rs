//! Runs the socket pipeline of [`crate::socket_services`] once: starts the four service
//! processes (readers first, as `run` does), lets the publisher send its poses, collects
//! the reports.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Duration;

use anyhow::Context;
use shared_intent::services::PipelineConfig;

use crate::child::{Scratch, Worker};
use crate::net::Transport;
use crate::socket_services::WorkerReport;

/// First argument that makes a bench binary run a socket service (see [`crate::worker_dispatch`]).
pub const SOCKET_WORKER: &str = "__socket-service";

/// One run of the socket pipeline.
#[derive(Debug, Clone)]
pub struct SocketRun {
    pub reports: BTreeMap<String, WorkerReport>,
}

impl SocketRun {
    pub fn poses(&self) -> u64 {
        self.reports.get("publish").map_or(0, |r| r.sent)
    }

    pub fn commands(&self) -> u64 {
        self.reports.get("actuate").map_or(0, |r| r.received)
    }

    pub fn e2e(&self) -> crate::stats::Pct {
        self.reports
            .get("actuate")
            .and_then(|r| r.latency.get("end_to_end").copied())
            .unwrap_or_default()
    }
}

/// Runs the pipeline over `t` with the configuration `cfg` (`cfg.publish.poses` poses at
/// `cfg.rate_hz`); `me` is the bench binary.
pub fn run_sockets(t: Transport, cfg: &PipelineConfig, me: &Path) -> anyhow::Result<SocketRun> {
    let scratch = Scratch::new(&format!("sock-{}", t.name()))?;
    let config = scratch.0.join("config.toml");
    std::fs::write(&config, cfg.to_toml())
        .with_context(|| format!("writing {}", config.display()))?;
    let base = |role: &str| {
        vec![
            SOCKET_WORKER.to_string(),
            role.to_string(),
            t.name().to_string(),
            config.display().to_string(),
            scratch.0.display().to_string(),
        ]
    };
    let up = Duration::from_secs(30);
    let mut actuate = Worker::start("actuate", me, &base("actuate"))?;
    let a_addr = actuate.expect("listen", up)?;
    let mut blend = Worker::start("blend", me, &[base("blend"), vec![a_addr]].concat())?;
    let b_addr = blend.expect("listen", up)?;
    let mut infer = Worker::start("infer", me, &[base("infer"), vec![b_addr.clone()]].concat())?;
    let i_addr = infer.expect("listen", up)?;
    let mut publish = Worker::start(
        "publish",
        me,
        &[base("publish"), vec![i_addr, b_addr]].concat(),
    )?;
    let run_for =
        Duration::from_secs_f64(cfg.publish.poses as f64 / cfg.rate_hz) + Duration::from_secs(30);
    let mut reports = BTreeMap::new();
    for w in [&mut publish, &mut infer, &mut blend, &mut actuate] {
        let line = w.expect("report", run_for)?;
        let r: WorkerReport = serde_json::from_str(&line).context("a socket service's report")?;
        reports.insert(r.role.clone(), r);
    }
    for w in [publish, infer, blend, actuate] {
        w.wait(Duration::from_secs(10))?;
    }
    Ok(SocketRun { reports })
}
