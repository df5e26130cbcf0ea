//! Every fault-injection case against the real infer, blend and actuate services: what each
//! receiver counted, how many commands reached the arm and the fastest one, as a markdown
//! table on stdout (the same runs `tests/hardening_*.rs` make,
//! with the counts shown instead of asserted).
//!
//!     cargo build --release --workspace
//!     target/release/hardening

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent::assist::AssistConfig;
use shared_intent::behavior::{Component, Model, Preprocessing, SedsParams, TrainingReport};
use shared_intent::runtime::report::ServiceReport;
use shared_intent_bench::child::terminate;
use shared_intent_testkit::inject::CASES;

#[derive(Debug, Parser)]
struct Args {
    /// Pose rate, Hz.
    #[arg(long, default_value_t = 200.0)]
    rate: f64,
    /// Seconds per case.
    #[arg(long, default_value_t = 1.2)]
    duration: f64,
    /// Only these cases (default: all).
    #[arg(long, value_delimiter = ',')]
    cases: Vec<String>,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
}

/// Per case: the receiver that must count it, the counter, what the pipeline does, the test.
const EXPECTED: [(&str, &str, &str, &str); 26] = [
    (
        "nan-position",
        "infer, blend",
        "not_finite",
        "pose dropped; the good pose with the same seq is answered",
    ),
    ("inf-position", "infer, blend", "not_finite", "pose dropped"),
    (
        "huge-position",
        "infer, blend",
        "out_of_range",
        "pose dropped",
    ),
    (
        "bad-quaternion",
        "infer, blend",
        "bad_quaternion",
        "pose dropped",
    ),
    (
        "stamp-future",
        "infer, blend",
        "stamp_future",
        "pose dropped",
    ),
    (
        "stamp-past",
        "infer, blend",
        "stamp_past",
        "pose dropped (older than `max_age_ns` = 2 s)",
    ),
    ("stamp-zero", "infer, blend", "stamp_zero", "pose dropped"),
    (
        "seq-backwards",
        "infer, blend",
        "seq_backwards",
        "stale pose dropped; commands stay in seq order",
    ),
    (
        "seq-repeat",
        "infer, blend",
        "seq_repeat",
        "duplicate dropped; one command per seq",
    ),
    (
        "seq-jump",
        "infer, blend",
        "seq_jump",
        "accepted; skipped seqs counted as missing",
    ),
    (
        "seq-restart",
        "infer, blend, actuate",
        "seq_restart",
        "accepted (newer stamps): the device's new count is followed",
    ),
    (
        "goal-count",
        "infer, blend",
        "goal_count",
        "set dropped; the valid set stays in force",
    ),
    (
        "nan-goal",
        "infer, blend",
        "not_finite",
        "set dropped; the valid set stays in force",
    ),
    (
        "goals-change",
        "infer, blend",
        "goal_set_changed",
        "accepted; predictors re-target; intents on another set are never blended",
    ),
    (
        "still",
        "infer",
        "at_rest",
        "accepted; posterior finite, no non-finite intent reached blend",
    ),
    (
        "tracking-lost",
        "infer, blend",
        "tracking_lost",
        "accepted; infer does not observe it, blend answers with a hold (u* = 0, α = 0)",
    ),
    (
        "intent-nan",
        "blend",
        "not_finite",
        "rogue intent dropped; infer's intent is used",
    ),
    ("intent-best", "blend", "bad_index", "rogue intent dropped"),
    (
        "intent-confidence",
        "blend",
        "out_of_range",
        "rogue intent dropped",
    ),
    ("intent-plan", "blend", "not_finite", "rogue intent dropped"),
    (
        "intent-version",
        "blend",
        "goal_set_mismatch",
        "valid but for another goal set: never blended",
    ),
    (
        "intent-sum",
        "blend",
        "out_of_range",
        "rogue intent dropped (probabilities must sum to 1)",
    ),
    (
        "command-nan",
        "actuate",
        "not_finite",
        "rogue command dropped; the arm follows blend",
    ),
    (
        "command-huge",
        "actuate",
        "out_of_range",
        "rogue command dropped",
    ),
    (
        "command-alpha",
        "actuate",
        "out_of_range",
        "rogue command dropped",
    ),
    (
        "command-fast",
        "actuate",
        "speed_limit",
        "5 m/s command dropped (limit `assist.speed_limit`)",
    ),
];

fn test_name(case: &str) -> String {
    let file = if case.starts_with("intent-") || case.starts_with("command-") {
        "hardening_rogue"
    } else if case.starts_with("seq-") {
        "hardening_seq"
    } else if case.contains("goal") {
        "hardening_goals"
    } else {
        "hardening_pose"
    };
    format!("`{file}::{}`", case.replace('-', "_"))
}

fn write_linear_model(path: &Path) -> anyhow::Result<()> {
    let params = SedsParams {
        dim: 3,
        components: vec![Component {
            prior: 1.0,
            mu_x: vec![0.0; 3],
            sigma_x: vec![0.01, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.01],
            a: vec![-2.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, -2.0],
        }],
    };
    Model::new(params, Preprocessing::default(), TrainingReport::default())?.save(path)?;
    Ok(())
}

fn start(exe: &Path, role: &str, args: &[&str]) -> anyhow::Result<Child> {
    Command::new(exe)
        .arg(role)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .with_context(|| format!("starting {role}"))
}

struct Measured {
    bad: u64,
    issues: [String; 3],
    commands: usize,
    after_last_bad: usize,
    max_speed: f64,
    non_finite: usize,
}

fn issues(r: &ServiceReport) -> String {
    if r.issues.is_empty() {
        return "–".into();
    }
    r.issues
        .iter()
        .map(|(k, n)| format!("{k} {n}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn run_case(exe: &Path, dir: &Path, case: &str, args: &Args) -> anyhow::Result<Measured> {
    let prefix = format!(
        "si_hardening_{}_{}",
        std::process::id(),
        case.replace('-', "_")
    );
    let model = dir.join("model.json");
    write_linear_model(&model)?;
    let log = dir.join(format!("{case}.csv"));
    let rep = ["infer", "blend", "actuate"].map(|r| dir.join(format!("{case}-{r}.json")));
    let rate = args.rate.to_string();
    let common = [
        "--prefix",
        prefix.as_str(),
        "--rate",
        rate.as_str(),
        "--quiet",
    ];
    let s = |p: &Path| p.to_string_lossy().into_owned();
    let (log_s, r0, r1, r2, model_s) = (s(&log), s(&rep[0]), s(&rep[1]), s(&rep[2]), s(&model));
    let mut actuate = start(
        exe,
        "actuate",
        &[&common[..], &["--log", &log_s, "--report", &r2]].concat(),
    )?;
    let mut blend = start(exe, "blend", &[&common[..], &["--report", &r1]].concat())?;
    let mut infer = start(
        exe,
        "infer",
        &[&common[..], &["--model", &model_s, "--report", &r0]].concat(),
    )?;
    let injector = exe.with_file_name("shared-intent-inject");
    let out = Command::new(&injector)
        .args(["--prefix", &prefix, "--case", case, "--rate", &rate])
        .args(["--duration", &args.duration.to_string(), "--wait", "20"])
        .output()
        .with_context(|| {
            format!(
                "running {} (cargo build --release --workspace builds it)",
                injector.display()
            )
        })?;
    if !out.status.success() {
        bail!(
            "inject --case {case}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&out.stdout).context("inject summary")?;
    std::thread::sleep(Duration::from_millis(150));
    terminate(&mut infer, "infer", Duration::from_secs(20))?;
    terminate(&mut blend, "blend", Duration::from_secs(20))?;
    terminate(&mut actuate, "actuate", Duration::from_secs(20))?;
    let reports = rep.map(|p| ServiceReport::read(&p));
    let [ri, rb, ra] = reports;
    let (ri, rb, ra) = (ri?, rb?, ra?);
    let text = std::fs::read_to_string(&log).context("command log")?;
    let last_bad = summary["last_bad_seq"].as_u64();
    let mut commands = 0;
    let mut after = 0;
    let mut max_speed = 0.0f64;
    let mut non_finite = 0;
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let v: Vec<f64> = f[3..6]
            .iter()
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let flags: u32 = f[14].parse().unwrap_or(0);
        if v.iter().any(|x| !x.is_finite()) {
            non_finite += 1;
        }
        max_speed = max_speed.max((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        if flags & ipc_types::command_flags::SAFE_STOP == 0 {
            commands += 1;
            after += 1;
            if Some(f[0].parse().unwrap_or(u64::MAX)) == last_bad {
                after = 0;
            }
        }
    }
    Ok(Measured {
        bad: summary["bad"].as_u64().unwrap_or(0),
        issues: [issues(&ri), issues(&rb), issues(&ra)],
        commands,
        after_last_bad: after,
        max_speed,
        non_finite,
    })
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let exe = shared_intent_bench::iox_run::service_exe(args.exe.clone())?;
    let dir = std::env::temp_dir().join(format!("si_hardening_{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let limit = AssistConfig::default().speed_limit;
    let mut body = format!(
        "Each case of `shared-intent-inject` against the real `infer`, `blend` and `actuate` \
         processes over shared memory, {} Hz for {} s, one bad message per 10 poses, the last \
         fifth clean. Columns: the receiver that must count the case and its counter; what \
         each service counted (its report's `issues`); commands the arm executed, those after \
         the last bad message, the fastest (limit {limit} m/s) and the non-finite ones. The \
         test named in the last column asserts the counter, exit 0 of every service, \
         commands after the last bad message, and no command non-finite or above the limit.\n\n\
         | case | receiver | counter | what the pipeline did | bad sent | infer counted | blend counted | actuate counted | commands (after last bad) | max \\|u*\\| m/s | non-finite | test |\n\
         | --- | --- | --- | --- | ---: | --- | --- | --- | ---: | ---: | ---: | --- |\n",
        args.rate, args.duration
    );
    for (_, case, _) in CASES {
        if !args.cases.is_empty() && !args.cases.iter().any(|c| c == case) {
            continue;
        }
        let (_, receiver, counter, did) = EXPECTED
            .iter()
            .find(|e| e.0 == case)
            .copied()
            .with_context(|| format!("no expectation for case {case}"))?;
        let m = run_case(&exe, &dir, case, &args).with_context(|| format!("case {case}"))?;
        let row = format!(
            "| `{case}` | {receiver} | `{counter}` | {did} | {} | {} | {} | {} | {} ({}) | {:.3} | {} | {} |\n",
            m.bad,
            m.issues[0],
            m.issues[1],
            m.issues[2],
            m.commands,
            m.after_last_bad,
            m.max_speed,
            m.non_finite,
            test_name(case)
        );
        eprint!("{row}");
        body += &row;
    }
    let _ = std::fs::remove_dir_all(&dir);
    print!("{body}");
    Ok(())
}
