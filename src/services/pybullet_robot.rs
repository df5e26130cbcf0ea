//! PyBullet's Franka Panda (`examples/pybullet/panda_robot.py`) as the pipeline's robot, in
//! `actuate`'s place: the command that starts it placed, bounded and timed out as the
//! configuration places, bounds and times out actuate's own arm, and a handle that waits for
//! it to be up and stops it with its summary.
//!
//! Why a Python process and not a library: it is the independent robot. Nothing of it was
//! written against the Rust arm, so an error the Rust model and its tests share shows up as a
//! difference here. It speaks only the documented contract (docs/interfaces.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

use super::config::PipelineConfig;
use super::supervisor::Children;

/// The script, relative to the repository's root.
pub const SCRIPT: &str = "examples/pybullet/panda_robot.py";

/// How long the arm may take to load, drive to its start and open its ports: PyBullet loads
/// in about a second, a drive across the scene takes a few more, a loaded host doubles it.
const READY_WITHIN: Duration = Duration::from_secs(60);

/// Its role among the supervised children.
const ROLE: &str = "panda_robot.py";

/// Where the robot comes from: a Python with pybullet, numpy and iceoryx2, and the script.
#[derive(Debug, Clone)]
pub struct PybulletRobot {
    pub python: PathBuf,
    pub script: PathBuf,
}

impl PybulletRobot {
    /// The script in the source tree this binary was built from, run by `python`.
    pub fn from_source_tree(python: impl Into<PathBuf>) -> Self {
        Self {
            python: python.into(),
            script: Path::new(env!("CARGO_MANIFEST_DIR")).join(SCRIPT),
        }
    }

    /// The command that starts the arm on `cfg`'s prefix, start, placement (`arm_centre`,
    /// `arm_yaw`), workspace box and command timeout, writing its JSON summary to `summary`.
    /// Its stdout (the summary again) is discarded; stderr is the caller's to direct.
    pub fn command(&self, cfg: &PipelineConfig, summary: &Path) -> Command {
        let point = |v: [f64; 3]| format!("{},{},{}", v[0], v[1], v[2]);
        let a = &cfg.actuate;
        let mut cmd = Command::new(&self.python);
        cmd.env("PYTHONDONTWRITEBYTECODE", "1")
            .arg(&self.script)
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

    /// Starts the arm for `cfg` with its files in `dir` (`name`.summary.json, .stderr, .ready;
    /// the command log at `cfg.actuate.log` when set) and waits until it is at its start with
    /// its ports open.
    pub fn start(
        &self,
        cfg: &PipelineConfig,
        dir: &Path,
        name: &str,
    ) -> anyhow::Result<RunningRobot> {
        let summary = dir.join(format!("{name}.summary.json"));
        let stderr = dir.join(format!("{name}.stderr"));
        let ready = dir.join(format!("{name}.ready"));
        let _ = std::fs::remove_file(&ready);
        let err = std::fs::File::create(&stderr)
            .with_context(|| format!("creating {}", stderr.display()))?;
        let mut cmd = self.command(cfg, &summary);
        cmd.arg("--ready").arg(&ready).stderr(err);
        if let Some(log) = &cfg.actuate.log {
            cmd.arg("--log").arg(log);
        }
        let child = cmd.spawn().with_context(|| {
            format!(
                "cannot start {} {}",
                self.python.display(),
                self.script.display()
            )
        })?;
        let mut robot = RunningRobot {
            children: Children {
                procs: vec![(ROLE, child)],
            },
            summary,
            stderr,
        };
        let until = Instant::now() + READY_WITHIN;
        while !ready.exists() {
            if let Some(status) = robot.children.try_wait(ROLE)? {
                bail!(
                    "panda_robot.py exited with {status} before it was ready: {}",
                    robot.stderr_text()
                );
            }
            if Instant::now() > until {
                bail!(
                    "panda_robot.py was not ready within {READY_WITHIN:?}: {}",
                    robot.stderr_text()
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(robot)
    }
}

/// A running PyBullet arm, supervised as `run` supervises its services
/// ([`Children`]: SIGTERM, SIGKILL after the grace period; stopped so when dropped).
pub struct RunningRobot {
    children: Children,
    summary: PathBuf,
    stderr: PathBuf,
}

impl RunningRobot {
    /// What it wrote on stderr (its refusals, warnings and errors).
    pub fn stderr_text(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap_or_default()
    }

    /// SIGTERM, then its JSON summary (which it writes on the signal).
    pub fn stop(mut self) -> anyhow::Result<serde_json::Value> {
        let status = self.children.stop(ROLE)?;
        if !status.success() {
            bail!("panda_robot.py failed ({status}): {}", self.stderr_text());
        }
        let text = std::fs::read_to_string(&self.summary).with_context(|| {
            format!("panda_robot.py left no summary {}", self.summary.display())
        })?;
        serde_json::from_str(&text).with_context(|| format!("{}", self.summary.display()))
    }
}
