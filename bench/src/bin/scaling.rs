//! How the per-step cost of SDD and SPD grows with the goals, the window N, the model's
//! components K and the dimension d (one parameter at a time around N = 20, K = 8, d = 3,
//! 8 goals), in thread CPU time per steady step (one new observation, one step), as
//! markdown tables and PNG plots (docs/img/scaling_*.png); then the end-to-end p99 of the
//! real iceoryx2 pipeline at 1 kHz against the number of goals.
//!
//!     cargo build --release --workspace
//!     target/release/scaling
//!
//! Between them, every predictor (the baselines, fusion and likelihood too) against the goals,
//! 8 to 128 (`ipc_types::MAX_GOALS`).
//!
//! With `--json` it prints only `{"rows": [{"method", "goals", "window", "components",
//! "dim", "median_us", "p99_us"}], "pipeline": [{"method", "goals", "poses", "lost",
//! "e2e_p50_us", "e2e_p99_us", "runs", "e2e_p99_min_us", "e2e_p99_max_us", "lost_all_runs",
//! …}]}`: every sweep point for every predictor, the median and p99 of individually timed
//! steps (thread CPU time) pooled over the passes, and the end-to-end sweep (each point its
//! run of median p99 over `--e2e-repeat` runs; none with `--e2e-duration 0`); no tables or
//! plots.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Context;
use clap::Parser;
use glam::DVec3;
use shared_intent::behavior::Gmr;
use shared_intent::intent::{Method, SpdConfig};
use shared_intent::services::PipelineConfig;
use shared_intent_bench::gmr_params;
use shared_intent_bench::iox_run::{run_iox, service_exe};
use shared_intent_bench::predictor_timing::{
    calibrate, hand_path, predictor, ring_goals, time_each_step, time_steps, StepKind,
};
use shared_intent_bench::scaling_plot::{plot_scaling, Curve};
use shared_intent_bench::stats::{cell, median_p90, Lat};

#[derive(Debug, Parser)]
struct Args {
    /// Samples per point (each of about --sample-ms of CPU).
    #[arg(long, default_value_t = 15)]
    samples: usize,
    #[arg(long, default_value_t = 30.0)]
    sample_ms: f64,
    /// Passes over each sweep; a point's figure is the median over the passes, so a burst
    /// of load on the machine during one pass does not bend a curve.
    #[arg(long, default_value_t = 3)]
    rounds: usize,
    /// Where the PNGs go.
    #[arg(long, default_value = "docs/img")]
    img_dir: PathBuf,
    /// Seconds per end-to-end run (0 skips the end-to-end sweep).
    #[arg(long, default_value_t = 5.0)]
    e2e_duration: f64,
    /// Runs per end-to-end point, interleaved by round; a point's row is its run of median
    /// end-to-end p99 (one run on a shared host can hold a burst of another tenant's), with
    /// the p99's range over the runs beside it.
    #[arg(long, default_value_t = 3)]
    e2e_repeat: usize,
    /// Predictors of the end-to-end sweep.
    #[arg(long, value_delimiter = ',', default_value = "spd,sdd,likelihood")]
    e2e_methods: Vec<String>,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Print the per-step rows as JSON instead of the report (see the module docs).
    #[arg(long)]
    json: bool,
    /// Individually timed steps per point and pass in `--json` mode.
    #[arg(long, default_value_t = 3000)]
    json_steps: usize,
}

/// One `--json` row.
#[derive(Debug, serde::Serialize)]
struct Row {
    method: &'static str,
    goals: usize,
    window: usize,
    components: usize,
    dim: usize,
    median_us: f64,
    p99_us: f64,
}

/// Per-step median and p99 of `method` at `p`, every step timed, pooled over `rounds`.
fn measure_each(method: Method, p: Point, args: &Args) -> anyhow::Result<(f64, f64)> {
    let gmr = Arc::new(Gmr::new(&gmr_params::params(p.k, p.d))?);
    let goals = ring_goals(p.goals, 30.0, p.d);
    let z = if p.d == 3 { 10.0 } else { 0.0 };
    let path = hand_path(&gmr, DVec3::new(45.0, -40.0, z), goals[0], 3.0, p.d, 4000);
    let horizon = SpdConfig::default().horizon;
    let mut lat = Lat::new();
    for _ in 0..args.rounds.max(1) {
        let mut pred = predictor(method, gmr.clone(), p.n, horizon, &goals);
        time_each_step(pred.as_mut(), &path, p.n, args.json_steps, &mut lat);
    }
    let s = lat.summary();
    Ok((s.p50, s.p99))
}

/// The `--json` report: every point of every sweep (the base point once), both methods.
fn json_rows(sweeps: &[Sweep], args: &Args) -> anyhow::Result<String> {
    let mut points: Vec<Point> = Vec::new();
    for sweep in sweeps {
        for &v in &sweep.values {
            let mut p = BASE;
            (sweep.set)(&mut p, v);
            let seen = points
                .iter()
                .any(|q| (q.goals, q.n, q.k, q.d) == (p.goals, p.n, p.k, p.d));
            if !seen {
                points.push(p);
            }
        }
    }
    let mut rows = Vec::new();
    for p in points {
        for method in Method::ALL {
            let name = method.as_str();
            eprintln!(
                "{name}: {} goals, N = {}, K = {}, d = {}",
                p.goals, p.n, p.k, p.d
            );
            let (median_us, p99_us) = measure_each(method, p, args)?;
            rows.push(Row {
                method: name,
                goals: p.goals,
                window: p.n,
                components: p.k,
                dim: p.d,
                median_us,
                p99_us,
            });
        }
    }
    let pipeline = if args.e2e_duration > 0.0 {
        end_to_end(args)?
    } else {
        Vec::new()
    };
    Ok(serde_json::to_string_pretty(
        &serde_json::json!({ "rows": rows, "pipeline": pipeline }),
    )?)
}

/// The goal counts of the goals sweeps and of the end-to-end sweep.
const GOAL_COUNTS: [usize; 8] = [1, 2, 4, 8, 16, 32, 64, 128];

/// One point of the end-to-end sweep: its run of median end-to-end p99, and the spread of
/// that p99 and the losses over all its runs.
#[derive(Debug, Clone, serde::Serialize)]
struct PipelineRow {
    method: String,
    goals: usize,
    poses: u64,
    lost: u64,
    runs: usize,
    e2e_p99_min_us: f64,
    e2e_p99_max_us: f64,
    /// Poses lost over all the point's runs.
    lost_all_runs: u64,
    e2e_p50_us: f64,
    e2e_p99_us: f64,
    e2e_p999_us: f64,
    inference_p50_us: f64,
    inference_p99_us: f64,
    skipped: u64,
    stale: u64,
}

/// The real iceoryx2 pipeline at 1 kHz in the default wait mode, per method and goal count,
/// `--e2e-repeat` rounds over all the points (so a burst on the host hits one run of a
/// point, not all of them), each point's row its run of median end-to-end p99.
fn end_to_end(args: &Args) -> anyhow::Result<Vec<PipelineRow>> {
    let exe = service_exe(args.exe.clone())?;
    let points: Vec<(&String, usize)> = args
        .e2e_methods
        .iter()
        .flat_map(|m| GOAL_COUNTS.into_iter().map(move |g| (m, g)))
        .collect();
    let repeat = args.e2e_repeat.max(1);
    let mut runs: Vec<Vec<PipelineRow>> = vec![Vec::new(); points.len()];
    for round in 0..repeat {
        for (i, &(method, goals)) in points.iter().enumerate() {
            eprintln!(
                "end to end, round {}/{repeat}, {method}, {goals} goals",
                round + 1
            );
            runs[i].push(one_run(args, &exe, method, goals, round)?);
        }
    }
    Ok(runs
        .into_iter()
        .map(|mut r| {
            r.sort_by(|a, b| a.e2e_p99_us.total_cmp(&b.e2e_p99_us));
            let (min, max) = (r[0].e2e_p99_us, r[r.len() - 1].e2e_p99_us);
            let lost_all: u64 = r.iter().map(|x| x.lost).sum();
            let mut row = r[r.len() / 2].clone();
            row.runs = r.len();
            row.e2e_p99_min_us = min;
            row.e2e_p99_max_us = max;
            row.lost_all_runs = lost_all;
            row
        })
        .collect())
}

/// One end-to-end run of `method` with `goals` goals.
fn one_run(
    args: &Args,
    exe: &std::path::Path,
    method: &str,
    goals: usize,
    round: usize,
) -> anyhow::Result<PipelineRow> {
    let mut cfg = PipelineConfig {
        rate_hz: 1000.0,
        ..PipelineConfig::default()
    };
    cfg.publish.goal_count = goals;
    cfg.publish.poses = (args.e2e_duration * 1000.0).round() as u64;
    cfg.publish.wait_for_readers_s = 20.0;
    cfg.infer.method = method.to_string();
    cfg.prefix = format!("si_scaling_{}_{method}_{goals}_{round}", std::process::id());
    let run = run_iox(&cfg, exe).with_context(|| format!("{method}, {goals} goals"))?;
    let s = &run.summary;
    let st = |k: &str, f: fn(&shared_intent::runtime::latency::LatencySummary) -> f64| {
        s.stages.get(k).map_or(f64::NAN, f)
    };
    let p99 = st("end_to_end", |l| l.p99);
    Ok(PipelineRow {
        method: method.to_string(),
        goals,
        poses: s.poses_published,
        lost: s.lost,
        runs: 1,
        e2e_p99_min_us: p99,
        e2e_p99_max_us: p99,
        lost_all_runs: s.lost,
        e2e_p50_us: st("end_to_end", |l| l.p50),
        e2e_p99_us: p99,
        e2e_p999_us: st("end_to_end", |l| l.p999),
        inference_p50_us: st("inference", |l| l.p50),
        inference_p99_us: st("inference", |l| l.p99),
        skipped: s.skipped,
        stale: s.stale_commands,
    })
}

#[derive(Debug, Clone, Copy)]
struct Point {
    goals: usize,
    n: usize,
    k: usize,
    d: usize,
}

const BASE: Point = Point {
    goals: 8,
    n: 20,
    k: 8,
    d: 3,
};

/// (median, p90) µs of a steady step of `method` at `p`.
fn measure(method: Method, p: Point, args: &Args) -> anyhow::Result<(f64, f64)> {
    let gmr = Arc::new(Gmr::new(&gmr_params::params(p.k, p.d))?);
    let goals = ring_goals(p.goals, 30.0, p.d);
    let z = if p.d == 3 { 10.0 } else { 0.0 };
    let path = hand_path(&gmr, DVec3::new(45.0, -40.0, z), goals[0], 3.0, p.d, 4000);
    let horizon = SpdConfig::default().horizon;
    let mut pred = predictor(method, gmr, p.n, horizon, &goals);
    let steps = calibrate(
        pred.as_mut(),
        &path,
        p.n,
        StepKind::Steady,
        args.sample_ms * 1e-3,
    );
    Ok(time_steps(
        pred.as_mut(),
        &path,
        p.n,
        StepKind::Steady,
        args.samples,
        steps,
    ))
}

/// The medians over passes of the medians and of the p90s.
fn median_pair(xs: &[(f64, f64)]) -> (f64, f64) {
    let mut a: Vec<f64> = xs.iter().map(|x| x.0).collect();
    let mut b: Vec<f64> = xs.iter().map(|x| x.1).collect();
    let m = |v: &mut Vec<f64>| median_p90(v).map_or(f64::NAN, |x| x.0);
    (m(&mut a), m(&mut b))
}

/// log(c_b / c_a) / log(x_b / x_a): the local exponent of the growth between two points.
fn exponent(a: (f64, f64), b: (f64, f64)) -> f64 {
    (b.1 / a.1).ln() / (b.0 / a.0).ln()
}

struct Sweep {
    name: &'static str,
    x_desc: &'static str,
    file: &'static str,
    values: Vec<usize>,
    set: fn(&mut Point, usize),
}

fn main() -> anyhow::Result<()> {
    if let Some(code) = shared_intent_bench::worker_dispatch() {
        std::process::exit(code);
    }
    let args = Args::parse();
    let load = shared_intent_bench::cpu::load_average().unwrap_or([f64::NAN; 3]);
    let mut out = format!(
        "scaling: steady SDD/SPD steps, thread CPU time, {} samples of ~{} ms per point and pass, median over {} passes, SPD horizon {}, load average {:.2}\n\n",
        args.samples,
        args.sample_ms,
        args.rounds,
        SpdConfig::default().horizon,
        load[0]
    );
    let sweeps = [
        Sweep {
            name: "goals",
            x_desc: "goals",
            file: "scaling_goals.png",
            values: GOAL_COUNTS.to_vec(),
            set: |p, v| p.goals = v,
        },
        Sweep {
            name: "window N",
            x_desc: "window N (observations)",
            file: "scaling_window.png",
            values: vec![10, 20, 40, 80],
            set: |p, v| p.n = v,
        },
        Sweep {
            name: "components K",
            x_desc: "GMM components K",
            file: "scaling_components.png",
            values: vec![2, 4, 6, 8, 10, 12],
            set: |p, v| p.k = v,
        },
        Sweep {
            name: "dimension d",
            x_desc: "dimension d",
            file: "",
            values: vec![2, 3],
            set: |p, v| p.d = v,
        },
    ];
    if args.json {
        println!("{}", json_rows(&sweeps, &args)?);
        return Ok(());
    }
    // One table for every sweep (each varies one parameter, the others at the base point);
    // growth exponents and pictures below it.
    let _ = writeln!(
        out,
        "Each row varies one parameter; the others stay at {} goals, N = {}, K = {}, d = {}.\n",
        BASE.goals, BASE.n, BASE.k, BASE.d
    );
    out += "| parameter | value | SDD median µs | SDD p90 µs | SPD median µs | SPD p90 µs | SPD µs per goal |\n|---|---|---|---|---|---|---|\n";
    let mut growth = Vec::new();
    let mut pictures = Vec::new();
    for sweep in &sweeps {
        let mut sdd = Vec::new();
        let mut spd = Vec::new();
        // [value][method] -> per-pass (median, p90)
        let mut passes = vec![[Vec::new(), Vec::new()]; sweep.values.len()];
        for pass in 0..args.rounds.max(1) {
            for (i, &v) in sweep.values.iter().enumerate() {
                let mut p = BASE;
                (sweep.set)(&mut p, v);
                eprintln!("{} = {v}, pass {}", sweep.name, pass + 1);
                passes[i][0].push(measure(Method::Sdd, p, &args)?);
                passes[i][1].push(measure(Method::Spd, p, &args)?);
            }
        }
        for (&v, pass) in sweep.values.iter().zip(&passes) {
            let mut p = BASE;
            (sweep.set)(&mut p, v);
            let a = median_pair(&pass[0]);
            let b = median_pair(&pass[1]);
            let _ = writeln!(
                out,
                "| {} | {v} | {} | {} | {} | {} | {} |",
                sweep.name,
                cell(a.0, 2),
                cell(a.1, 2),
                cell(b.0, 1),
                cell(b.1, 1),
                cell(b.0 / p.goals as f64, 2)
            );
            sdd.push((v as f64, a.0, a.1));
            spd.push((v as f64, b.0, b.1));
        }
        let (first, last) = (0, sweep.values.len() - 1);
        let ex = |c: &[(f64, f64, f64)], i: usize, j: usize| {
            exponent((c[i].0, c[i].1), (c[j].0, c[j].1))
        };
        growth.push(format!(
            "{}: SDD {} / {}, SPD {} / {}",
            sweep.name,
            cell(ex(&sdd, first, last), 2),
            cell(ex(&sdd, last.saturating_sub(1), last), 2),
            cell(ex(&spd, first, last), 2),
            cell(ex(&spd, last.saturating_sub(1), last), 2),
        ));
        if !sweep.file.is_empty() {
            let path = args.img_dir.join(sweep.file);
            plot_scaling(
                &format!("Per-step cost against {}", sweep.name),
                sweep.x_desc,
                &[
                    Curve {
                        label: "SDD",
                        points: sdd,
                    },
                    Curve {
                        label: "SPD",
                        points: spd,
                    },
                ],
                &path,
            )?;
            pictures.push(format!("![{}]({})", sweep.name, path.display()));
        }
    }
    let _ = writeln!(
        out,
        "\nGrowth exponent (log-log slope of the median) over the whole range / between the two largest values: {}.\n\n{}\n",
        growth.join("; "),
        pictures.join(" ")
    );
    print!("{out}");

    print!("{}", every_predictor(&args)?);
    if args.e2e_duration > 0.0 {
        let mut e2e = String::from(
            "#### End to end against goals, iceoryx2 pipeline, 1 kHz, default wait mode, default model and window\n\nEach point's run of median e2e p99 over its runs (rounds over all points), the p99's range over them, and the poses lost over all of them.\n\n| method | goals | runs × poses | lost (all runs) | e2e p50 µs | e2e p99 µs | p99 range over runs µs | e2e p99.9 µs | inference p50 µs | inference p99 µs | skipped | stale |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
        );
        for r in end_to_end(&args)? {
            let _ = writeln!(
                e2e,
                "| {} | {} | {} × {} | {} | {} | {} | {}–{} | {} | {} | {} | {} | {} |",
                r.method,
                r.goals,
                r.runs,
                r.poses,
                r.lost_all_runs,
                cell(r.e2e_p50_us, 1),
                cell(r.e2e_p99_us, 1),
                cell(r.e2e_p99_min_us, 1),
                cell(r.e2e_p99_max_us, 1),
                cell(r.e2e_p999_us, 1),
                cell(r.inference_p50_us, 1),
                cell(r.inference_p99_us, 1),
                r.skipped,
                r.stale
            );
        }
        println!("{e2e}");
    }
    Ok(())
}

/// Every predictor's steady step against the goals (the others at the base point): median
/// and p90 over the passes, as the sweeps above.
fn every_predictor(args: &Args) -> anyhow::Result<String> {
    let goals = [8usize, 16, 32, 64, 128];
    let mut out = format!(
        "#### Every predictor against goals, N = {}, K = {}, d = {}: steady-step median µs (p90)\n\n| method |",
        BASE.n, BASE.k, BASE.d
    );
    for g in goals {
        let _ = write!(out, " {g} goals |");
    }
    out += " µs per goal at 128 |\n|---|";
    out += &"---|".repeat(goals.len() + 1);
    out += "\n";
    for method in Method::ALL {
        let mut cells = Vec::new();
        let mut last = f64::NAN;
        for g in goals {
            let p = Point { goals: g, ..BASE };
            eprintln!("{}: {g} goals", method.as_str());
            let passes: Vec<(f64, f64)> = (0..args.rounds.max(1))
                .map(|_| measure(method, p, args))
                .collect::<anyhow::Result<_>>()?;
            let (median, p90) = median_pair(&passes);
            last = median;
            cells.push(format!("{} ({})", cell(median, 1), cell(p90, 1)));
        }
        let _ = writeln!(
            out,
            "| {} | {} | {} |",
            method.as_str(),
            cells.join(" | "),
            cell(last / 128.0, 2)
        );
    }
    out += "\n";
    Ok(out)
}
