//! Online adaptation's cost to the hot path: the same recorded reaches through the whole
//! pipeline with `[infer] adapt` off and on, in alternating pairs in one run, at 1 kHz. With
//! it on, infer hands every observation to its worker and the worker refits after every
//! approach (each refit 0.1–0.3 s of one core, on a two-core machine shared with the four
//! services): the inference and end-to-end percentiles say whether the budgets hold while
//! refits run. Prints a Markdown table.
//!
//!     cargo build --release --workspace
//!     target/release/adapt_latency --pairs 3

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use shared_intent::services::orchestrate::RunSummary;
use shared_intent::services::PipelineConfig;
use shared_intent_bench::cpu::{steal_percent, steal_ticks};
use shared_intent_bench::iox_run::{run_iox, service_exe};

#[derive(Debug, Parser)]
struct Args {
    /// Pairs of runs (off, on).
    #[arg(long, default_value_t = 3)]
    pairs: usize,
    /// Reaches per run (each 1.5 s and a 0.6 s rest).
    #[arg(long, default_value_t = 10)]
    reaches: usize,
    /// Pose rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
}

const GOALS: [[f64; 3]; 2] = [[0.3, 0.1, 0.05], [-0.25, 0.15, 0.0]];

fn main() -> anyhow::Result<()> {
    if let Some(code) = shared_intent_bench::worker_dispatch() {
        std::process::exit(code);
    }
    let args = Args::parse();
    anyhow::ensure!(args.pairs >= 1, "--pairs must be at least 1");
    let exe = service_exe(args.exe)?;
    let dir = std::env::temp_dir().join(format!("si-adapt-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let (csv, rows) = shared_intent_testkit::reaches::reaches_csv(
        [0.0, -0.3, 0.0],
        &GOALS,
        args.reaches,
        args.rate,
    );
    let poses = dir.join("poses.csv");
    std::fs::write(&poses, csv).context("writing the reaches")?;
    let goals = dir.join("goals.csv");
    let goal_rows: String = GOALS
        .iter()
        .map(|g| format!("{},{},{}\n", g[0], g[1], g[2]))
        .collect();
    std::fs::write(&goals, format!("x,y,z\n{goal_rows}")).context("writing the goals")?;
    let mut cfg = PipelineConfig {
        rate_hz: args.rate,
        ..PipelineConfig::default()
    };
    cfg.publish.source = shared_intent::services::config::SourceKind::Csv;
    cfg.publish.csv = Some(poses);
    cfg.publish.goals = Some(goals);
    cfg.publish.poses = rows as u64;
    cfg.publish.wait_for_readers_s = 20.0;
    let budget = cfg.budgets.inference;
    println!(
        "| adapt | run | poses | lost | inference p50 / p99 / p99.9 / max µs | inference misses | end-to-end p99 µs | end-to-end misses | model version / approaches | refits (median s) | dropped |"
    );
    println!("|---|---:|---:|---:|---|---:|---:|---:|---|---|---:|");
    let steal0 = steal_ticks();
    let mut p99 = [Vec::new(), Vec::new()];
    for pair in 0..args.pairs {
        for (i, adapt) in [false, true].into_iter().enumerate() {
            cfg.infer.adapt = adapt;
            cfg.prefix = format!("si_adapt_bench_{}_{pair}_{i}", std::process::id());
            let s: RunSummary = run_iox(&cfg, &exe)
                .with_context(|| format!("run {} with adapt {adapt}", pair + 1))?
                .summary;
            let stage = |name: &str| {
                s.stages
                    .get(name)
                    .copied()
                    .with_context(|| format!("the run summary has no '{name}' stage"))
            };
            let inf = stage("inference")?;
            let e2e = stage("end_to_end")?;
            p99[i].push(inf.p99);
            let a = s.adaptation.clone().unwrap_or_default();
            println!(
                "| {} | {} | {} | {} | {:.1} / {:.1} / {:.1} / {:.1} | {} | {:.1} | {} | {} | {} | {} ({:.2}) | {} |",
                if adapt { "on" } else { "off" },
                pair + 1,
                s.poses_published,
                s.lost,
                inf.p50,
                inf.p99,
                inf.p999,
                inf.max,
                s.budget_misses.get("inference").copied().unwrap_or(0),
                e2e.p99,
                s.budget_misses.get("end_to_end").copied().unwrap_or(0),
                if adapt { format!("v{}", a.model_version) } else { "-".into() },
                if adapt { a.approaches.to_string() } else { "-".into() },
                a.refits,
                a.refit_median_s,
                a.dropped_observations,
            );
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let ratios: Vec<f64> = p99[1]
        .iter()
        .zip(&p99[0])
        .map(|(on, off)| on / off)
        .collect();
    println!();
    println!(
        "Inference p99 with adaptation on / off, pair by pair: {} (mean {:.2}); the budget is {} µs at p{}. {} poses per run at {} Hz; steal {} over the runs.",
        ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>().join(", "),
        mean(&ratios),
        budget.value_us,
        budget.percentile,
        rows,
        args.rate,
        steal_percent(steal0, steal_ticks()).map_or("unknown".into(), |s| format!("{s:.1} %")),
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
