//! `run --ros2`: the pipeline with the bridge as its input device, in one command. infer,
//! blend and actuate run as child processes (started and stopped as `run` does, see
//! [`crate::services::orchestrate`]); the bridge runs in this process until the duration
//! passes or Ctrl-C, then the children are stopped in pipeline order.

use std::time::Duration;

use anyhow::Context;

use crate::runtime::clock::monotonic_ns;
use crate::runtime::report::ServiceReport;
use crate::runtime::StopToken;
use crate::services::orchestrate::{spawn, Children, Scratch};
use crate::services::PipelineConfig;

/// The services the bridge feeds, in start order (readers first).
const ROLES: [&str; 3] = ["actuate", "blend", "infer"];

/// Runs the pipeline with the bridge for `duration_s` (or until `stop`); the bridge's report
/// and the children's, by role.
pub fn run(
    cfg: &PipelineConfig,
    duration_s: Option<f64>,
    stop: &StopToken,
) -> anyhow::Result<(ServiceReport, Vec<ServiceReport>)> {
    let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
    let dir = std::env::temp_dir().join(format!(
        "shared-intent-ros2-{}-{}",
        std::process::id(),
        monotonic_ns()
    ));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let scratch = Scratch(dir);
    let config = scratch.0.join("config.toml");
    std::fs::write(&config, cfg.to_toml())
        .with_context(|| format!("writing {}", config.display()))?;
    let report_path = |role: &str| scratch.0.join(format!("{role}.json"));
    let mut children = Children { procs: Vec::new() };
    for role in ROLES {
        match spawn(&exe, role, &config, &report_path(role)) {
            Ok(c) => children.procs.push((role, c)),
            Err(e) => {
                children.kill_all();
                return Err(e);
            }
        }
    }
    if let Some(d) = duration_s {
        let s = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(d));
            s.request();
        });
    }
    let bridge = super::run(cfg, stop);
    if bridge.is_err() {
        children.kill_all();
    }
    let bridge = bridge?;
    let mut reports = Vec::new();
    for role in ["infer", "blend", "actuate"] {
        let status = children.stop(role)?;
        anyhow::ensure!(status.success(), "the {role} service failed ({status})");
        reports.push(
            ServiceReport::read(&report_path(role))
                .with_context(|| format!("the {role} service left no report"))?,
        );
    }
    Ok((bridge, reports))
}
