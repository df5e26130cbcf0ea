//! Speed of the Rust SDD and SPD steps against the numpy reference of the paper's equations
//! (bench/reference/reference.py) on the same model, goals and window, with the agreement
//! of their costs checked on that window. Both sides are timed in CPU time (process CPU for
//! Python, thread CPU for Rust), so load on the machine does not favour either.
//!
//!     python3 -m venv /tmp/perf-venv && /tmp/perf-venv/bin/pip install numpy
//!     SHARED_INTENT_PYTHON=/tmp/perf-venv/bin/python \
//!       cargo run --release -p shared-intent-bench --bin reference_speed

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;

use anyhow::{bail, Context};
use clap::Parser;
use glam::DVec3;
use shared_intent::behavior::{Gmr, SedsParams};
use shared_intent::intent::{Method, Posterior, Window};
use shared_intent_bench::gmr_params;
use shared_intent_bench::predictor_timing::{
    calibrate, hand_path, predictor, ring_goals, time_steps, StepKind, DT,
};
use shared_intent_bench::stats::cell;

#[derive(Debug, Parser)]
struct Args {
    /// Goals.
    #[arg(long, default_value_t = 8)]
    goals: usize,
    /// Steps the reference times per invocation.
    #[arg(long, default_value_t = 30)]
    repeat: usize,
    /// Invocations of the reference (the median is reported).
    #[arg(long, default_value_t = 5)]
    runs: usize,
    /// SPD horizon (points of the predicted continuation).
    #[arg(long, default_value_t = 10)]
    horizon: usize,
    /// Python with numpy [default: $SHARED_INTENT_PYTHON, else python3].
    #[arg(long)]
    python: Option<String>,
}

struct Setup {
    name: String,
    params: SedsParams,
    n: usize,
    goals: Vec<DVec3>,
    start: DVec3,
    wobble: f64,
}

fn median(mut xs: Vec<f64>) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs.get(xs.len() / 2).copied().unwrap_or(f64::NAN)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let python = args
        .python
        .clone()
        .or_else(|| std::env::var("SHARED_INTENT_PYTHON").ok())
        .unwrap_or_else(|| "python3".into());
    let ok = Command::new(&python)
        .args(["-c", "import numpy"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        bail!("{python} cannot import numpy; set SHARED_INTENT_PYTHON to a Python with numpy");
    }
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let script = root.join("reference/reference.py");
    let default_model = shared_intent::services::defaults::model()?;
    let k_default = default_model.params.components.len();
    let setups = [
        Setup {
            name: format!("default model (K = {k_default}, d = 3), N = 12"),
            params: default_model.params.clone(),
            n: 12,
            goals: ring_goals(args.goals, 0.2, 3),
            start: DVec3::new(0.35, -0.45, 0.05),
            wobble: 0.05,
        },
        Setup {
            name: "synthetic K = 8, d = 3, N = 20".into(),
            params: gmr_params::params(8, 3),
            n: 20,
            goals: ring_goals(args.goals, 30.0, 3),
            start: DVec3::new(45.0, -40.0, 10.0),
            wobble: 3.0,
        },
    ];
    println!(
        "| setup | method | numpy µs/step | Rust steady µs/step (median, p90) | ratio steady | Rust rebuild µs/step | ratio rebuild | max relative cost difference |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for s in &setups {
        let gmr = Arc::new(Gmr::new(&s.params)?);
        let path = hand_path(&gmr, s.start, s.goals[0], s.wobble, 3, 4000);
        // The window both sides score: the last N observations of the path's first 60.
        let window_obs = &path[60 - s.n..60];
        let v3 = |v: DVec3| vec![v.x, v.y, v.z];
        let job = serde_json::json!({
            "model": {"params": serde_json::to_value(&s.params)?},
            "goals": s.goals.iter().map(|g| v3(*g)).collect::<Vec<_>>(),
            "window": {
                "positions": window_obs.iter().map(|o| v3(o.position)).collect::<Vec<_>>(),
                "velocities": window_obs.iter().map(|o| v3(o.velocity)).collect::<Vec<_>>(),
            },
            "epsilon": 0.01,
            "spd": {"dt": DT, "horizon": args.horizon},
            "repeat": args.repeat,
            "clock": "cpu",
        });
        let mut numpy: Vec<serde_json::Value> = Vec::new();
        for _ in 0..args.runs.max(1) {
            let mut child = Command::new(&python)
                .arg(&script)
                .stdin(Stdio::piped())
                .stdout(Stdio::piped())
                .spawn()
                .with_context(|| format!("starting {python} {}", script.display()))?;
            child
                .stdin
                .take()
                .context("no stdin")?
                .write_all(job.to_string().as_bytes())?;
            let out = child.wait_with_output()?;
            if !out.status.success() {
                bail!("the reference failed ({})", out.status);
            }
            numpy.push(serde_json::from_slice(&out.stdout).context("the reference's JSON")?);
        }
        for (method, key) in [(Method::Sdd, "sdd"), (Method::Spd, "spd")] {
            let np_us = median(
                numpy
                    .iter()
                    .filter_map(|v| v["seconds_per_step"][key].as_f64())
                    .collect(),
            ) * 1e6;
            // Agreement on the very window numpy scored (a fresh predictor fed its path).
            let mut p = predictor(method, gmr.clone(), s.n, args.horizon, &s.goals);
            let mut w = Window::new(s.n);
            let mut post = Posterior::default();
            for o in &path[..60] {
                w.push(*o);
                p.step(&w, &mut post);
            }
            let np_costs = numpy[0][key]["costs"].as_array().context("costs")?;
            let mut max_rel = 0.0f64;
            for (g, c) in np_costs.iter().enumerate() {
                let c = c.as_f64().context("cost")?;
                max_rel = max_rel.max((post.costs[g] - c).abs() / c.abs().max(1e-12));
            }
            let mut p = predictor(method, gmr.clone(), s.n, args.horizon, &s.goals);
            let steps = calibrate(p.as_mut(), &path, s.n, StepKind::Steady, 0.05);
            let (steady, steady90) =
                time_steps(p.as_mut(), &path, s.n, StepKind::Steady, 15, steps);
            let steps = calibrate(p.as_mut(), &path, s.n, StepKind::Rebuild, 0.05);
            let (rebuild, _) = time_steps(p.as_mut(), &path, s.n, StepKind::Rebuild, 15, steps);
            println!(
                "| {} | {key} | {} | {} ({}) | {}× | {} | {}× | {:.1e} |",
                s.name,
                cell(np_us, 1),
                cell(steady, 2),
                cell(steady90, 2),
                cell(np_us / steady, 0),
                cell(rebuild, 2),
                cell(np_us / rebuild, 0),
                max_rel
            );
        }
    }
    Ok(())
}
