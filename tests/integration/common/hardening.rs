//! The harness of the hardening tests: the real infer, blend and actuate services under one
//! prefix, `inject --case CASE` feeding them, then the checks every case must pass.

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use super::*;

/// Pose rate and length of one injection run (short: there are two dozen cases).
pub const RATE: &str = "200";
pub const DURATION: &str = "1.2";

/// One row of the actuator's command log.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    pub seq: u64,
    pub velocity: [f64; 3],
    pub alpha: f64,
    pub goal_id: i64,
    pub flags: u32,
}

fn parse_f(field: &str, line: &str) -> f64 {
    // Rust prints non-finite values as NaN / inf, which parse back.
    field
        .parse()
        .unwrap_or_else(|e| panic!("log field {field:?} in {line:?}: {e}"))
}

pub fn read_rows(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("command log");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), 18, "log row {l:?}");
            Row {
                seq: f[0].parse().expect("seq"),
                velocity: [parse_f(f[3], l), parse_f(f[4], l), parse_f(f[5], l)],
                alpha: parse_f(f[12], l),
                goal_id: f[13].parse().expect("goal_id"),
                flags: f[14].parse().expect("flags"),
            }
        })
        .collect()
}

/// What one case produced.
pub struct Outcome {
    pub case: String,
    pub infer: serde_json::Value,
    pub blend: serde_json::Value,
    pub actuate: serde_json::Value,
    /// The injector's JSON summary.
    pub injected: serde_json::Value,
    pub rows: Vec<Row>,
}

impl Outcome {
    /// The counter `kind` in `role`'s report (0 when absent).
    pub fn issue(&self, role: &str, kind: &str) -> u64 {
        self.report(role)["issues"][kind].as_u64().unwrap_or(0)
    }

    pub fn report(&self, role: &str) -> &serde_json::Value {
        match role {
            "infer" => &self.infer,
            "blend" => &self.blend,
            "actuate" => &self.actuate,
            _ => panic!("no role {role}"),
        }
    }

    /// Asserts that `role` counted `kind` at least once, with the reports in the message.
    pub fn expect(&self, role: &str, kind: &str) {
        assert!(
            self.issue(role, kind) > 0,
            "{}: {role} did not count {kind}; issues: infer {} blend {} actuate {}; injected {}",
            self.case,
            self.infer["issues"],
            self.blend["issues"],
            self.actuate["issues"],
            self.injected
        );
    }

    /// Asserts that `role` counted nothing of `kind`.
    pub fn expect_none(&self, role: &str, kind: &str) {
        assert_eq!(
            self.issue(role, kind),
            0,
            "{}: {role} counted {kind}: {}",
            self.case,
            self.report(role)["issues"]
        );
    }
}

/// Runs `case` through a real pipeline and checks what holds for every case: each service
/// ran until stopped and exited 0; commands kept flowing after the last bad message; no
/// command in the actuator's log is non-finite, faster than the speed limit or has α
/// outside [0, 1].
pub fn run_case(case: &str) -> Outcome {
    let dir = tmp();
    let prefix = unique_prefix(&format!("h_{}", case.replace('-', "_")));
    let model = p(dir.path(), "model.json");
    write_linear_model(&model);
    let log = p(dir.path(), "log.csv");
    let reports = ["infer", "blend", "actuate"].map(|r| p(dir.path(), &format!("{r}.json")));
    let common = ["--prefix", prefix.as_str(), "--rate", RATE, "--quiet"];
    let actuate = Proc::start(
        "actuate",
        &[&common[..], &["--log", s(&log), "--report", s(&reports[2])]].concat(),
    );
    let blend = Proc::start(
        "blend",
        &[&common[..], &["--report", s(&reports[1])]].concat(),
    );
    let infer = Proc::start(
        "infer",
        &[
            &common[..],
            &["--model", s(&model), "--report", s(&reports[0])],
        ]
        .concat(),
    );
    let out = Command::new(inject_exe())
        .args([
            "--prefix",
            &prefix,
            "--case",
            case,
            "--rate",
            RATE,
            "--duration",
            DURATION,
            "--every",
            "10",
            "--wait",
            "20",
        ])
        .output()
        .expect("start inject");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "inject --case {case} failed: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let injected: serde_json::Value =
        serde_json::from_str(stdout.lines().last().unwrap_or("")).expect("inject summary");
    // Lets the last commands through: pose to command takes well under 1 ms here (SCHED_FIFO,
    // pipeline lock held), 150 ms is over 100× that, and 30 periods at 200 Hz.
    std::thread::sleep(Duration::from_millis(150));
    // Upstream first, so each stage drains what the one before sent.
    for proc in [infer, blend, actuate] {
        let role = proc.role.clone();
        let status = proc.stop();
        assert!(status.success(), "{case}: {role} exited with {status}");
    }
    let [infer, blend, actuate] = reports.map(|r| read_report(&r));
    let rows = read_rows(&log);
    let o = Outcome {
        case: case.into(),
        infer,
        blend,
        actuate,
        injected,
        rows,
    };
    check_safe_and_flowing(&o);
    o
}

fn check_safe_and_flowing(o: &Outcome) {
    let limit = shared_intent::assist::AssistConfig::default().speed_limit;
    let case = &o.case;
    for r in &o.rows {
        assert!(
            r.velocity.iter().all(|v| v.is_finite()) && r.alpha.is_finite(),
            "{case}: non-finite command {r:?}"
        );
        let speed = r.velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(
            speed <= limit * (1.0 + 1e-9),
            "{case}: {speed} m/s in {r:?}"
        );
        assert!((0.0..=1.0).contains(&r.alpha), "{case}: alpha in {r:?}");
    }
    let commands: Vec<&Row> = o
        .rows
        .iter()
        .filter(|r| r.flags & ipc_types::command_flags::SAFE_STOP == 0)
        .collect();
    let good_poses = (o.injected["poses"].as_u64().unwrap_or(0))
        .saturating_sub(o.injected["bad"].as_u64().unwrap_or(0));
    assert!(
        commands.len() as u64 >= good_poses / 2,
        "{case}: {} commands for {good_poses} good poses",
        commands.len()
    );
    // Commands after the last bad message: the rows behind the last one answering its pose
    // (by position in the log, since seq-restart reuses seq numbers).
    let last_bad = o.injected["last_bad_seq"]
        .as_u64()
        .unwrap_or_else(|| panic!("{case}: no bad message was sent: {}", o.injected));
    let at = commands
        .iter()
        .rposition(|r| r.seq == last_bad)
        .unwrap_or_else(|| panic!("{case}: no command answers pose {last_bad}"));
    let after = commands.len() - at - 1;
    assert!(
        after >= 10,
        "{case}: only {after} commands after the last bad message (seq {last_bad})"
    );
}
