//! The real iceoryx2 pipeline (`shared_intent::services::orchestrate::run_with`), with the
//! CPU time of each of its four service processes: the bench binary passes itself as the
//! service executable and, started so, runs as a thin wrapper ([`crate::cpu::wrap_main`])
//! around the real `shared-intent` service, measuring it with wait4.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use shared_intent::services::orchestrate::{run_with, RunSummary};
use shared_intent::services::PipelineConfig;

use crate::cpu::{read_wrapped, CpuTime, WRAP_DIR, WRAP_EXE};

/// One run of the iceoryx2 pipeline.
#[derive(Debug, Clone)]
pub struct IoxRun {
    pub summary: RunSummary,
    /// CPU time per service role.
    pub cpu: BTreeMap<String, CpuTime>,
}

/// The `shared-intent` binary: `explicit`, else next to the running bench binary.
pub fn service_exe(explicit: Option<PathBuf>) -> anyhow::Result<PathBuf> {
    let exe = match explicit {
        Some(e) => e,
        None => std::env::current_exe()?
            .parent()
            .context("the bench binary has no directory")?
            .join("shared-intent"),
    };
    if !exe.exists() {
        bail!(
            "{} not found; build it with cargo build --release --workspace",
            exe.display()
        );
    }
    Ok(exe)
}

/// Runs the pipeline once with `cfg` (its prefix should be unique). The calling binary must
/// call [`crate::cpu::wrap_main`] at the start of `main`.
pub fn run_iox(cfg: &PipelineConfig, service: &Path) -> anyhow::Result<IoxRun> {
    let dir = std::env::temp_dir().join(format!(
        "si-bench-cpu-{}-{}",
        std::process::id(),
        shared_intent::runtime::clock::monotonic_ns()
    ));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    // The children inherit these; this process never reads them again.
    std::env::set_var(WRAP_EXE, service);
    std::env::set_var(WRAP_DIR, &dir);
    let me = std::env::current_exe().context("cannot locate the bench binary")?;
    let result = run_with(cfg, &me, &shared_intent::runtime::StopToken::new());
    std::env::remove_var(WRAP_EXE);
    std::env::remove_var(WRAP_DIR);
    let cpu = read_wrapped(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(IoxRun {
        summary: result?,
        cpu: cpu?,
    })
}
