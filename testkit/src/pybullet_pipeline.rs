//! The pipeline with PyBullet's Panda in `actuate`'s place: the configuration `run --robot
//! panda` uses, and the command that starts `examples/pybullet/panda_robot.py` placed as
//! `actuate` places its own arm (home at `[actuate] arm_centre`, then driven to `start`)
//! and bounded by the same workspace box.
//! Shared by `tests/pybullet_panda.rs` (which checks) and the `arm` benchmark (which
//! publishes the figures), so both run the same pipeline.

use std::path::Path;
use std::process::{Command, Stdio};

use anyhow::{bail, Context};
use shared_intent::services::config::PipelineConfig;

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
    Ok(cfg)
}

/// Writes `cfg` as the TOML file the services read.
pub fn write_config(cfg: &PipelineConfig, path: &Path) -> anyhow::Result<()> {
    let text = toml::to_string(cfg).context("serialising the pipeline config")?;
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

/// The command that starts PyBullet's Panda on `cfg`'s prefix, start, placement, workspace
/// box and command timeout, writing its JSON summary to `summary`. Its stdout (the summary again)
/// is discarded; stderr is the caller's to direct.
pub fn panda_robot_command(
    python: &str,
    root: &Path,
    cfg: &PipelineConfig,
    summary: &Path,
) -> Command {
    let point = |v: [f64; 3]| format!("{},{},{}", v[0], v[1], v[2]);
    let a = &cfg.actuate;
    let mut cmd = Command::new(python);
    cmd.env("PYTHONDONTWRITEBYTECODE", "1")
        .arg(root.join("examples/pybullet/panda_robot.py"))
        .args(["--prefix", &cfg.prefix])
        .args(["--timeout-ms", &a.command_timeout_ms.to_string()])
        // `--flag=value`: a value starting with '-' would otherwise read as a flag.
        .arg(format!("--start={}", point(a.start)))
        .arg(format!("--yaw={}", a.arm_yaw))
        .arg("--summary")
        .arg(summary)
        .stdout(Stdio::null());
    if let Some(c) = a.arm_centre {
        cmd.arg(format!("--centre={}", point(c)));
    }
    if let Some(w) = &a.workspace {
        let (lo, hi) = (w.min, w.max);
        cmd.arg(format!(
            "--workspace={},{},{},{},{},{}",
            lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]
        ));
    }
    cmd
}
