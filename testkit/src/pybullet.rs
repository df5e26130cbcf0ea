//! PyBullet's Panda as the independent arm the Rust one is measured against
//! (`tests/peers/pybullet_fk.py`: one JSON request per line on stdin, one answer per line on
//! stdout), and the stop both arms are compared on. Shared by `tests/integration/pybullet_panda.rs`
//! (which checks) and the `arm` benchmark (which publishes the figures), so both ask the
//! same questions the same way.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use anyhow::{bail, Context};
use serde_json::{json, Value};
use shared_intent::arm::{ServoConfig, SimulatedArm, PANDA};

/// Where the stop comparisons start (pipeline frame, m) and how the base is turned.
pub const STOP_START: [f64; 3] = [0.1, -0.4, 0.02];
pub const STOP_YAW: f64 = std::f64::consts::FRAC_PI_2;

/// The running reference, asked one request at a time (a batch written whole could fill
/// both pipes and deadlock).
pub struct PybulletReference {
    child: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
}

impl PybulletReference {
    /// Starts `tests/peers/pybullet_fk.py` of the checkout at `root` with `python`.
    pub fn start(python: &str, root: &Path) -> anyhow::Result<Self> {
        let script = root.join("tests/peers/pybullet_fk.py");
        let mut child = Command::new(python)
            // No __pycache__ left in the checkout by the imports.
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .arg(&script)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .with_context(|| format!("starting {python} {}", script.display()))?;
        let stdin = child
            .stdin
            .take()
            .context("pybullet_fk.py stdin is not piped")?;
        let stdout = BufReader::new(
            child
                .stdout
                .take()
                .context("pybullet_fk.py stdout is not piped")?,
        );
        Ok(Self {
            child,
            stdin,
            stdout,
        })
    }

    /// The answer to `request`; an `{"error": …}` answer is an error naming it.
    pub fn ask(&mut self, request: &Value) -> anyhow::Result<Value> {
        writeln!(self.stdin, "{request}").context("writing to pybullet_fk.py")?;
        self.stdin.flush().context("flushing to pybullet_fk.py")?;
        let mut line = String::new();
        let n = self
            .stdout
            .read_line(&mut line)
            .context("reading from pybullet_fk.py")?;
        if n == 0 {
            bail!("pybullet_fk.py ended without answering {request}");
        }
        let answer: Value = serde_json::from_str(&line)
            .with_context(|| format!("pybullet_fk.py answered {line:?}"))?;
        if let Some(e) = answer.get("error") {
            bail!("pybullet_fk.py could not answer {request}: {e}");
        }
        Ok(answer)
    }

    /// The number `key` of an answer.
    pub fn number(answer: &Value, key: &str) -> anyhow::Result<f64> {
        answer[key]
            .as_f64()
            .with_context(|| format!("pybullet_fk.py answer without a number {key}: {answer}"))
    }

    /// The answer's `position`.
    pub fn position(&mut self, request: &Value) -> anyhow::Result<[f64; 3]> {
        let answer = self.ask(request)?;
        let p = answer["position"]
            .as_array()
            .filter(|p| p.len() == 3)
            .with_context(|| format!("pybullet_fk.py answered {answer} without a position"))?;
        let mut out = [0.0; 3];
        for (o, v) in out.iter_mut().zip(p) {
            *o = v
                .as_f64()
                .with_context(|| format!("pybullet_fk.py: non-numeric position in {answer}"))?;
        }
        Ok(out)
    }

    /// PyBullet's stop after 1 s at `speed` along +y from [`STOP_START`].
    pub fn stop_from(&mut self, speed: f64) -> anyhow::Result<StopFigures> {
        let answer = self.ask(&json!({
            "stop": { "start": STOP_START, "yaw": STOP_YAW, "steps": stop_commands(speed) }
        }))?;
        Ok(StopFigures {
            time_s: Self::number(&answer, "time_s")?,
            distance_m: Self::number(&answer, "distance_m")?,
            peak_speed: Self::number(&answer, "peak_speed")?,
        })
    }
}

impl Drop for PybulletReference {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A controlled stop: time and hand distance to standstill, the hand's highest speed in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StopFigures {
    pub time_s: f64,
    pub distance_m: f64,
    pub peak_speed: f64,
}

/// The commands before the stop: 1 s at `speed` along +y, one per 1 ms step.
pub fn stop_commands(speed: f64) -> Vec<[f64; 3]> {
    vec![[0.0, speed, 0.0]; 1000]
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// The Rust Panda's stop after the same commands as [`PybulletReference::stop_from`].
pub fn rust_stop_from(speed: f64) -> anyhow::Result<StopFigures> {
    let mut arm = SimulatedArm::at_home(PANDA, ServoConfig::default(), STOP_START, STOP_YAW, 1e-3)
        .context("the Panda at home at the stop's start")?;
    for v in stop_commands(speed) {
        arm.follow(v);
    }
    let from = arm.position();
    let (mut steps, mut peak) = (0usize, 0.0f64);
    while !arm.at_rest() {
        arm.stop();
        steps += 1;
        peak = peak.max(norm(arm.velocity()));
        if steps >= 10_000 {
            bail!("the Rust arm did not stop in 10 s from {speed} m/s");
        }
    }
    let p = arm.position();
    Ok(StopFigures {
        time_s: steps as f64 * arm.dt(),
        distance_m: norm([p[0] - from[0], p[1] - from[1], p[2] - from[2]]),
        peak_speed: peak,
    })
}
