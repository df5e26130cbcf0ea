//! Helpers for the pipeline integration tests: real service processes of the built binary
//! over real shared memory, each test under its own prefix. Pipelines never overlap: every
//! test that starts services holds the [`pipeline_lock`] (a [`Proc`] takes it itself), so
//! tests in one binary and test binaries run side by side take turns. Run as root, every
//! service spins at SCHED_FIFO; two pipelines at once on two cores would starve each other
//! and turn every wall-clock bound into a coin toss.
//!
//! Tests needing something outside the repository ask [`peers`] for it (the one skip
//! policy: fail under CI, skip loudly elsewhere); the resources a prefix left behind are
//! listed by [`left_behind`], which fails when it cannot list.

#![allow(dead_code)]

pub mod hardening;
pub mod peers;
pub mod tap;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

pub const EXE: &str = env!("CARGO_BIN_EXE_shared-intent");

/// The fault injector of the testkit crate, built beside [`EXE`] by
/// `cargo test --workspace` (its own CLI test needs it).
pub fn inject_exe() -> PathBuf {
    let exe = Path::new(EXE).with_file_name("shared-intent-inject");
    assert!(
        exe.exists(),
        "{} is missing: run the tests with cargo test --workspace (or cargo build --workspace first)",
        exe.display()
    );
    exe
}

/// A prefix no other test (or earlier run) uses.
pub fn unique_prefix(name: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    format!(
        "si_test_{name}_{}_{}",
        std::process::id(),
        nanos % 1_000_000_000
    )
}

pub use shared_intent_testkit::pipeline_lock::PipelineLock;

thread_local! {
    static HELD: std::cell::RefCell<std::sync::Weak<PipelineLock>> =
        const { std::cell::RefCell::new(std::sync::Weak::new()) };
}

/// Waits until no other test (or benchmark) runs a pipeline, then holds the machine-wide
/// lock until the returned guard (and every other guard this thread took meanwhile) is
/// dropped. Re-entrant on one thread: a test holding it can start any number of [`Proc`]s.
pub fn pipeline_lock() -> std::sync::Arc<PipelineLock> {
    if let Some(held) = HELD.with(|h| h.borrow().upgrade()) {
        return held;
    }
    let lock = std::sync::Arc::new(
        PipelineLock::acquire().unwrap_or_else(|e| panic!("the pipeline lock: {e}")),
    );
    HELD.with(|h| *h.borrow_mut() = std::sync::Arc::downgrade(&lock));
    lock
}

/// A started service; killed on drop if still running. Holds the pipeline lock.
pub struct Proc {
    pub role: String,
    pub child: Child,
    _lock: std::sync::Arc<PipelineLock>,
}

impl Proc {
    pub fn start(role: &str, args: &[&str]) -> Self {
        let lock = pipeline_lock();
        let child = Command::new(EXE)
            .arg(role)
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {role}: {e}"));
        Self {
            role: role.into(),
            child,
            _lock: lock,
        }
    }

    /// A process the caller started itself (its own stdio), under the pipeline lock.
    pub fn adopt(role: &str, child: Child) -> Self {
        Self {
            role: role.into(),
            child,
            _lock: pipeline_lock(),
        }
    }

    pub fn signal(&self, sig: i32) {
        // SAFETY: signalling our own child.
        unsafe { libc::kill(self.child.id() as i32, sig) };
    }

    /// SIGTERM and wait (at most 20 s) for a clean exit.
    pub fn stop(mut self) -> ExitStatus {
        self.signal(libc::SIGTERM);
        self.wait(Duration::from_secs(20))
    }

    pub fn wait(&mut self, timeout: Duration) -> ExitStatus {
        let until = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait().expect("try_wait") {
                return s;
            }
            assert!(
                Instant::now() < until,
                "{} did not exit in {timeout:?}",
                self.role
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn kill(mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Writes a CSV of positions: a straight approach from `from` towards `a`, turning after
/// `turn_at` rows towards `b`, `rows` rows in all, at `speed` m per row.
pub fn write_path(
    path: &Path,
    from: [f64; 3],
    a: [f64; 3],
    b: [f64; 3],
    turn_at: usize,
    rows: usize,
    step: f64,
) {
    let mut p = from;
    let mut text = String::from("x,y,z\n");
    for i in 0..rows {
        text += &format!("{},{},{}\n", p[0], p[1], p[2]);
        let target = if i < turn_at { a } else { b };
        let d: Vec<f64> = (0..3).map(|k| target[k] - p[k]).collect();
        let n = d.iter().map(|v| v * v).sum::<f64>().sqrt();
        if n > step {
            for k in 0..3 {
                p[k] += step * d[k] / n;
            }
        }
    }
    std::fs::write(path, text).expect("write path");
}

pub fn write_goals(path: &Path, goals: &[[f64; 3]]) {
    let mut text = String::from("x,y,z\n");
    for g in goals {
        text += &format!("{},{},{}\n", g[0], g[1], g[2]);
    }
    std::fs::write(path, text).expect("write goals");
}

/// A model file for a simple stable system f̂(ξ) = −2ξ (one component), so tests do not
/// depend on a learned model.
pub fn write_linear_model(path: &Path) {
    use shared_intent::behavior::{Component, Model, Preprocessing, SedsParams, TrainingReport};
    let params = SedsParams {
        dim: 3,
        components: vec![Component {
            prior: 1.0,
            mu_x: vec![0.0; 3],
            sigma_x: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
            a: vec![-2.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, -2.0],
        }],
    };
    let model = Model::new(params, Preprocessing::default(), TrainingReport::default())
        .expect("a stable model");
    model.save(path).expect("save model");
}

pub fn read_report(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("no report {}: {e}", path.display()));
    serde_json::from_str(&text).expect("report json")
}

/// Reads the actuator's command log: (seq, flags, goal_id, vx, vy, vz) per row.
pub fn read_log(path: &Path) -> Vec<(u64, u32, i64, [f64; 3])> {
    let text = std::fs::read_to_string(path).expect("command log");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].parse().unwrap(),
                f[14].parse().unwrap(),
                f[13].parse().unwrap(),
                [
                    f[3].parse().unwrap(),
                    f[4].parse().unwrap(),
                    f[5].parse().unwrap(),
                ],
            )
        })
        .collect()
}

pub fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().expect("tempdir")
}

pub fn p(dir: &Path, name: &str) -> PathBuf {
    dir.join(name)
}

pub fn s(path: &Path) -> &str {
    path.to_str().expect("utf-8 path")
}

/// The SCHED_FIFO priority `auto` asks for on behalf of each service of `run`: every stage
/// above the stages it feeds (`runtime::scheduling`), on the base 50.
pub fn auto_priority(role: &str) -> u8 {
    match role {
        "publish" => 54,
        "infer" => 53,
        "blend" => 52,
        "actuate" => 51,
        other => panic!("no chain place for a service named {other}"),
    }
}

/// The JSON object a successful `run --json` printed.
pub fn json_of(out: &std::process::Output) -> serde_json::Value {
    assert!(out.status.success(), "run failed: {}", out.status);
    let text = String::from_utf8_lossy(&out.stdout);
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

/// Runs the repository's Python script `script` (a path from the repository root) with
/// `args` and returns the JSON it printed; a failed script or output that is not JSON fails
/// the test with the script's stderr or output.
pub fn python_json(python: &str, script: &str, args: &[&Path]) -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(script);
    let out = std::process::Command::new(python)
        .arg(&path)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{python} {}: {e}", path.display()));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{script} failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("{script} printed no JSON ({e}): {stdout}"))
}

/// A stable two-component 3-D model (a swirl into a tight attractor at the origin) for tests
/// of the predictors that need a real f̂ but no learning.
pub fn two_component_gmr() -> std::sync::Arc<shared_intent::behavior::Gmr> {
    use shared_intent::behavior::{Component, Gmr, SedsParams};
    let p = SedsParams {
        dim: 3,
        components: vec![
            Component {
                prior: 0.5,
                mu_x: vec![0.0, -0.4, 0.0],
                sigma_x: vec![0.06, 0.0, 0.0, 0.0, 0.06, 0.0, 0.0, 0.0, 0.06],
                a: vec![-3.0, -3.0, 0.0, 3.0, -3.0, 0.0, 0.0, 0.0, -3.0],
            },
            Component {
                prior: 0.5,
                mu_x: vec![0.0; 3],
                sigma_x: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
                a: vec![-3.0, 0.0, 0.0, 0.0, -3.0, 0.0, 0.0, 0.0, -3.0],
            },
        ],
    };
    std::sync::Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
}

/// A one-second `run --json` under `prefix`: it must succeed and deliver commands (a fresh
/// pipeline after whatever the test left behind). Returns the report.
pub fn brief_run(prefix: &str) -> serde_json::Value {
    let _pipeline = pipeline_lock();
    let out = Command::new(EXE)
        .args(["run", "--prefix", prefix, "--duration", "1", "--json"])
        .output()
        .expect("start run");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "run failed: {stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"));
    assert!(
        report["commands_received"].as_u64().unwrap_or(0) > 0,
        "{report}"
    );
    report
}

/// Nodes (alive or dead) and services whose names start with `prefix/`, as iceoryx2 lists
/// them under `config`; an error if either list cannot be read, so that "nothing left" is never claimed on a failed
/// look.
pub fn left_behind_in(
    config: &iceoryx2::config::Config,
    prefix: &str,
) -> Result<Vec<String>, String> {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    let start = format!("{prefix}/");
    let mut out = Vec::new();
    Node::<ipc::Service>::list(config, |state| {
        let details = match &state {
            NodeState::Alive(v) => v.details().clone(),
            NodeState::Dead(v) => v.details().clone(),
            // Another user's node, or one being created or removed this instant: its name
            // cannot be read, so it cannot be ours to account for.
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => None,
        };
        if let Some(d) = details {
            let name = d.name().as_str().to_string();
            if name.starts_with(&start) {
                out.push(format!("node {name}"));
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| format!("cannot list the iceoryx2 nodes: {e:?}"))?;
    <ipc::Service as iceoryx2::service::Service>::list(config, |details| {
        let name = details.static_details.name().as_str().to_string();
        if name.starts_with(&start) {
            out.push(format!("service {name}"));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| format!("cannot list the iceoryx2 services: {e:?}"))?;
    Ok(out)
}

/// What the pipeline under `prefix` left behind (global iceoryx2 config); panics when the
/// lists cannot be read.
pub fn left_behind(prefix: &str) -> Vec<String> {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    left_behind_in(iceoryx2::config::Config::global_config(), prefix)
        .unwrap_or_else(|e| panic!("cannot check what {prefix} left behind: {e}"))
}

/// Nodes under `prefix/` whose process died and whose resources nobody removed; panics when
/// the node list cannot be read.
pub fn dead_nodes(prefix: &str) -> Vec<String> {
    use iceoryx2::node::NodeView;
    use iceoryx2::prelude::*;
    set_log_level_from_env_or(LogLevel::Error);
    let start = format!("{prefix}/");
    let mut out = Vec::new();
    Node::<ipc::Service>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = &state {
            if let Some(d) = view.details() {
                let name = d.name().as_str();
                if name.starts_with(&start) {
                    out.push(name.to_string());
                }
            }
        }
        CallbackProgression::Continue
    })
    .unwrap_or_else(|e| panic!("cannot list the iceoryx2 nodes: {e:?}"));
    out
}
