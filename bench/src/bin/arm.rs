//! The arm at the end of the pipeline: how the Rust Panda (`shared_intent::arm`) compares
//! with PyBullet's Panda (the independent robot, `examples/pybullet/panda_robot.py`), and
//! what each robot does with the pipeline's commands. Prints markdown:
//!
//! 1. forward kinematics, the Rust DH chain against PyBullet's URDF, over random
//!    configurations within the joint limits;
//! 2. the controlled stop from 0.1 and 0.25 m/s (1 s along +y, then the stop): time and
//!    distance to standstill and the hand's peak speed, the point (which stops at once, as
//!    no arm can), the Rust Panda and PyBullet's;
//! 3. the pipeline on its defaults (`run`, simulated user) with each robot for the same
//!    duration: how far the robot is from the commanded path, the limits and the workspace
//!    box that acted, end-to-end latency and the prediction's accuracy. PyBullet's robot
//!    replaces `actuate` (the other three services are started one by one).
//!
//!     SHARED_INTENT_PYTHON=/tmp/shared-intent-ci-venv/bin/python target/release/arm --duration 10

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use serde_json::{json, Value};
use shared_intent::arm::{JOINTS, PANDA};
use shared_intent::services::config::PipelineConfig;
use shared_intent_bench::child::terminate;
use shared_intent_bench::iox_run::service_exe;
use shared_intent_testkit::pybullet::{rust_stop_from, PybulletReference};
use shared_intent_testkit::pybullet_pipeline::{panda_config, panda_robot_command, write_config};

#[derive(Debug, Parser)]
struct Args {
    /// Seconds of each pipeline run.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Random configurations for the forward-kinematics check.
    #[arg(long, default_value_t = 1000)]
    configurations: usize,
    /// Python with pybullet and iceoryx2 [default: $SHARED_INTENT_PYTHON].
    #[arg(long)]
    python: Option<String>,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
}

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/..");

/// How long a service or the robot may take to end after SIGTERM.
const SERVICE_GRACE: Duration = Duration::from_secs(15);

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// A reproducible configuration within the limits (splitmix64: the benchmark needs no RNG
/// crate for 7 numbers a row).
fn configuration(k: u64) -> [f64; JOINTS] {
    let mut state = k.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(26);
    let mut q = [0.0; JOINTS];
    for (i, qi) in q.iter_mut().enumerate() {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        let u = (z >> 11) as f64 / (1u64 << 53) as f64;
        let l = &PANDA.limits;
        *qi = l.lower[i] + u * (l.upper[i] - l.lower[i]);
    }
    q
}

fn kinematics(reference: &mut PybulletReference, n: usize) -> anyhow::Result<()> {
    let mut worst = 0.0f64;
    let mut sum = 0.0;
    let configurations: Vec<_> = std::iter::once(PANDA.home)
        .chain((0..n as u64).map(configuration))
        .collect();
    for q in &configurations {
        let p = PANDA.chain.forward(q).position;
        let theirs = reference.position(&json!({ "fk": q }))?;
        let d = distance([p.x, p.y, p.z], theirs);
        worst = worst.max(d);
        sum += d;
    }
    println!("Forward kinematics, the hand point (`panda_grasptarget`), Rust DH chain against PyBullet's URDF:\n");
    println!("| configurations | mean difference m | max difference m |");
    println!("|---:|---:|---:|");
    println!(
        "| {} (home + random within the limits) | {:.2e} | {:.2e} |\n",
        configurations.len(),
        sum / configurations.len() as f64,
        worst
    );
    Ok(())
}

fn stops(reference: &mut PybulletReference) -> anyhow::Result<()> {
    println!("Controlled stop after 1 s along +y (the command timeout's stop, IEC 60204-1 category 1): time and hand distance to standstill, the hand's peak speed during the stop (≤ the speed it had: a stop must not swing the hand faster).\n");
    println!("| from m/s | robot | time s | distance mm | peak m/s |");
    println!("|---:|---|---:|---:|---:|");
    for speed in [0.1, 0.25] {
        println!("| {speed} | point (stops at once: no arm can) | 0.000 | 0.0 | {speed:.3} |");
        let rust = rust_stop_from(speed)?;
        let theirs = reference.stop_from(speed)?;
        for (name, s) in [
            ("Rust Panda (synchronised ramp)", rust),
            ("PyBullet Panda", theirs),
        ] {
            println!(
                "| {speed} | {name} | {:.3} | {:.1} | {:.3} |",
                s.time_s,
                s.distance_m * 1e3,
                s.peak_speed
            );
        }
    }
    println!();
    Ok(())
}

struct Row {
    robot: String,
    commands: f64,
    e2e_p99_us: Option<f64>,
    accuracy: Option<f64>,
    tracking_mm: [Option<f64>; 3],
    limited: String,
    clipped: String,
    violations: String,
}

fn f(x: Option<f64>, digits: usize) -> String {
    x.map_or("–".into(), |v| format!("{v:.digits$}"))
}

/// `run --json` on `config_path`; `run` sets the poses from `--duration` itself (its default
/// 10 s otherwise), so the duration is passed again.
fn rust_run(exe: &Path, config_path: &Path, label: &str, duration: f64) -> anyhow::Result<Row> {
    let out = Command::new(exe)
        .args(["run", "--json", "--config"])
        .arg(config_path)
        .arg("--duration")
        .arg(duration.to_string())
        .stderr(Stdio::inherit())
        .output()
        .context("run --json")?;
    if !out.status.success() {
        bail!("run ({label}) failed ({})", out.status);
    }
    let r: Value = serde_json::from_slice(&out.stdout).context("run --json")?;
    Ok(Row {
        e2e_p99_us: r["latency_us"]["end_to_end"]["p99"].as_f64(),
        accuracy: r["prediction"]["accuracy"].as_f64(),
        ..rust_robot_row(label, &r["robot"], r["commands_received"].as_f64())
    })
}

/// A row from the robot figures of actuate's report (`RobotReport`).
fn rust_robot_row(label: &str, robot: &Value, commands: Option<f64>) -> Row {
    Row {
        robot: label.into(),
        commands: commands.unwrap_or(0.0),
        e2e_p99_us: None,
        accuracy: None,
        tracking_mm: [
            robot["tracking_p50_mm"].as_f64(),
            robot["tracking_p99_mm"].as_f64(),
            robot["tracking_max_mm"].as_f64(),
        ],
        limited: limited_steps(robot),
        clipped: robot["clipped_commands"].to_string(),
        violations: robot["limit_violations"].to_string(),
    }
}

fn service(exe: &Path, role: &str, config: &Path, report: &Path) -> anyhow::Result<Child> {
    Command::new(exe)
        .arg(role)
        .arg("--config")
        .arg(config)
        .arg("--report")
        .arg(report)
        .arg("--quiet")
        .spawn()
        .with_context(|| format!("starting {role}"))
}

/// The robot at the end of a pipeline started service by service.
#[derive(Clone, Copy, PartialEq)]
enum Actuator {
    /// `shared-intent actuate` on the config as given (`run` would add a reach box).
    Rust,
    /// PyBullet's Panda in actuate's place.
    Pybullet,
}

/// The pipeline started service by service on `cfg`, with `actuator` at its end.
fn services_run(
    exe: &Path,
    python: &str,
    cfg: &PipelineConfig,
    dir: &Path,
    actuator: Actuator,
) -> anyhow::Result<Row> {
    let prefix = &cfg.prefix;
    let config = dir.join(format!("{prefix}.toml"));
    write_config(cfg, &config)?;
    let summary = dir.join(format!("{prefix}-robot.json"));
    let mut robot = match actuator {
        Actuator::Rust => service(exe, "actuate", &config, &summary)?,
        Actuator::Pybullet => {
            let mut child = panda_robot_command(python, Path::new(ROOT), cfg, &summary)
                .spawn()
                .context("starting panda_robot.py")?;
            // The robot creates its topics and drives to the start first; give PyBullet
            // its start-up, and refuse to go on without it.
            for _ in 0..80 {
                if let Some(status) = child.try_wait()? {
                    bail!("panda_robot.py exited during its start-up ({status})");
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            child
        }
    };
    let mut others = Vec::new();
    for role in ["blend", "infer"] {
        let report = dir.join(format!("{prefix}-{role}.json"));
        others.push((role, service(exe, role, &config, &report)?));
    }
    let status = service(
        exe,
        "publish",
        &config,
        &dir.join(format!("{prefix}-publish.json")),
    )?
    .wait()
    .context("waiting for publish")?;
    if !status.success() {
        bail!("publish failed ({status})");
    }
    for (role, child) in others.iter_mut().rev() {
        terminate(child, role, SERVICE_GRACE)?;
    }
    terminate(&mut robot, "the robot", SERVICE_GRACE)?;
    let s: Value = serde_json::from_str(
        &std::fs::read_to_string(&summary).context("the robot left no summary")?,
    )
    .context("the robot's summary")?;
    Ok(match actuator {
        Actuator::Rust => rust_robot_row(
            "Rust Panda, services started one by one (as with PyBullet's)",
            &s["robot"],
            s["received"].as_f64(),
        ),
        Actuator::Pybullet => {
            let m = |q: &str| s["tracking_error_m"][q].as_f64().map(|v| v * 1e3);
            Row {
                robot: "PyBullet Panda, home at the scene's middle, same box (replaces actuate)"
                    .into(),
                commands: s["commands_taken"].as_f64().unwrap_or(0.0),
                e2e_p99_us: None,
                accuracy: None,
                tracking_mm: [m("p50"), m("p99"), m("max")],
                limited: "–".into(),
                clipped: s["clipped_commands"].to_string(),
                violations: if s["joint_limit_excess"].is_null() {
                    "0".into()
                } else {
                    format!("excess {}", s["joint_limit_excess"])
                },
            }
        }
    })
}

fn limited_steps(robot: &Value) -> String {
    format!(
        "{} / {} / {}",
        robot["velocity_saturated_steps"],
        robot["dynamics_limited_steps"],
        robot["position_limited_steps"]
    )
}

fn runs(exe: &Path, python: &str, args: &Args) -> anyhow::Result<()> {
    let dir = std::env::temp_dir().join(format!("si_bench_arm_{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let mut rows = Vec::new();
    for (n, (label, robot)) in [
        ("point", "point"),
        (
            "Rust Panda, home at the scene's middle (run's default)",
            "panda",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let prefix = format!("si_bench_arm_{}_{n}", std::process::id());
        let mut cfg = panda_config(exe, args.duration, &prefix)?;
        if robot == "point" {
            cfg.actuate.robot = shared_intent::arm::RobotKind::Point;
        }
        let path = dir.join(format!("run{n}.toml"));
        write_config(&cfg, &path)?;
        rows.push(rust_run(exe, &path, label, args.duration)?);
    }
    for actuator in [Actuator::Rust, Actuator::Pybullet] {
        let prefix = format!("si_bench_arm_{}_{}", std::process::id(), rows.len());
        let cfg = panda_config(exe, args.duration, &prefix)?;
        rows.push(services_run(exe, python, &cfg, &dir, actuator)?);
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!(
        "`run` on its defaults (simulated user, 50 Hz, {} s) with each robot. Tracking error is the hand's distance from the commanded path (the commands integrated); limited steps are 1 kHz control steps with a joint velocity scaled / acceleration or jerk limited / braking before a position limit.\n",
        args.duration
    );
    println!("| robot | commands | e2e p99 µs | accuracy | tracking p50 / p99 / max mm | limited steps | clipped commands | limit violations |");
    println!("|---|---:|---:|---:|---|---|---:|---:|");
    for r in rows {
        println!(
            "| {} | {} | {} | {} | {} / {} / {} | {} | {} | {} |",
            r.robot,
            r.commands,
            f(r.e2e_p99_us, 1),
            f(r.accuracy, 3),
            f(r.tracking_mm[0], 2),
            f(r.tracking_mm[1], 2),
            f(r.tracking_mm[2], 2),
            r.limited,
            r.clipped,
            r.violations
        );
    }
    println!();
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let exe = service_exe(args.exe.clone())?;
    let python = match args.python.clone() {
        Some(p) => p,
        None => std::env::var("SHARED_INTENT_PYTHON").context(
            "the PyBullet comparison needs a Python with pybullet and iceoryx2: set SHARED_INTENT_PYTHON or --python",
        )?,
    };
    let mut reference = PybulletReference::start(&python, Path::new(ROOT))?;
    kinematics(&mut reference, args.configurations)?;
    stops(&mut reference)?;
    drop(reference);
    runs(&exe, &python, &args)?;
    Ok(())
}
