//! `run --ros2`: the pipeline with the bridge as its input device, in one command. infer,
//! blend and actuate run as child processes (started and stopped as `run` does, see
//! [`crate::services::supervisor`]); the bridge runs in this process until the duration
//! passes or Ctrl-C, then the children are stopped in pipeline order.

use std::time::Duration;

use anyhow::Context;

use crate::runtime::report::ServiceReport;
use crate::runtime::StopToken;
use crate::services::supervisor::Services;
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
    let mut services = Services::start(&exe, cfg, &ROLES, "ros2")?;
    if let Some(d) = duration_s {
        let s = stop.clone();
        std::thread::spawn(move || {
            std::thread::sleep(Duration::from_secs_f64(d));
            s.request();
        });
    }
    // (On an error `services` is dropped, which stops the children.)
    let bridge = super::run(cfg, stop)?;
    services.stop_in_order()?;
    let reports = ["infer", "blend", "actuate"]
        .into_iter()
        .map(|role| services.report(role))
        .collect::<anyhow::Result<_>>()?;
    Ok((bridge, reports))
}
