//! The pipeline with PyBullet's Panda in `actuate`'s place: the configuration `run --robot
//! panda` uses, and the command that starts `examples/pybullet/panda_robot.py` placed as
//! `actuate` places its own arm (home at `[actuate] arm_centre`, then driven to `start`)
//! and bounded by the same workspace box.
//! Shared by `tests/integration/pybullet_panda.rs` (which checks) and the `arm` benchmark (which
//! publishes the figures), so both run the same pipeline.

use std::path::Path;
use std::process::Command;

use anyhow::{bail, Context};
use shared_intent::services::config::PipelineConfig;
use shared_intent::services::pybullet_robot::PybulletRobot;

/// `exe run --robot panda --print-config --duration D` on `prefix`, parsed.
pub fn panda_config(exe: &Path, duration_s: f64, prefix: &str) -> anyhow::Result<PipelineConfig> {
    let out = Command::new(exe)
        .args(["run", "--robot", "panda", "--print-config", "--duration"])
        .arg(duration_s.to_string())
        .output()
        .with_context(|| format!("{} run --print-config", exe.display()))?;
    if !out.status.success() {
        bail!(
            "run --print-config failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8(out.stdout).context("the printed config is not UTF-8")?;
    let mut cfg = PipelineConfig::from_toml(&text, Path::new("run --print-config"))
        .context("the printed config")?;
    cfg.prefix = prefix.to_string();
    // No lead: `run`'s simulated user is open loop (it never sees the robot), so the plan's
    // lead, which a person in the loop answers by commanding less (the closed-loop study),
    // integrates here into an offset between hand and arm that leaves the reach (tracking
    // p50 0.35–0.42 m with the default lead of 3). These runs measure how the arm follows
    // its commands and how it stops, not the arbitration.
    cfg.assist.lead_ratio = 1.0;
    Ok(cfg)
}

/// Writes `cfg` as the TOML file the services read.
pub fn write_config(cfg: &PipelineConfig, path: &Path) -> anyhow::Result<()> {
    let text = toml::to_string(cfg).context("serialising the pipeline config")?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The command that starts PyBullet's Panda from the repository at `root` on `cfg`'s prefix,
/// start, placement, workspace box and command timeout, writing its JSON summary to
/// `summary` ([`PybulletRobot::command`]).
pub fn panda_robot_command(
    python: &str,
    root: &Path,
    cfg: &PipelineConfig,
    summary: &Path,
) -> Command {
    PybulletRobot {
        python: python.into(),
        script: root.join(shared_intent::services::pybullet_robot::SCRIPT),
    }
    .command(cfg, summary)
}
