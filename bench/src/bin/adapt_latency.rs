//! Online adaptation's cost to the hot path: the same recorded reaches through the whole
//! pipeline with `[infer] adapt` off and on, in alternating pairs in one run, at 1 kHz. With
//! it on, infer hands every observation to its worker and the worker refits after every
//! approach (each refit 0.1–0.3 s of one core, on a two-core machine shared with the four
//! services): the inference and end-to-end percentiles say whether the budgets hold, and
//! infer's own histogram of the steps that overlapped a refit (the report's
//! `inference_during_refits`) says whether they hold while refits run. Prints a Markdown
//! table.
//!
//!     cargo build --release --workspace
//!     target/release/adapt_latency --pairs 3

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use shared_intent::runtime::latency::LatencySummary;
use shared_intent::services::adaptation::AdaptationReport;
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

/// What one run of a pair contributes to the table.
struct PairRun {
    inference: LatencySummary,
    end_to_end: LatencySummary,
    inference_misses: u64,
    end_to_end_misses: u64,
    adaptation: AdaptationReport,
}

impl PairRun {
    fn from_summary(s: &RunSummary) -> anyhow::Result<Self> {
        let stage = |name: &str| {
            s.stages
                .get(name)
                .copied()
                .with_context(|| format!("the run summary has no '{name}' stage"))
        };
        Ok(Self {
            inference: stage("inference")?,
            end_to_end: stage("end_to_end")?,
            inference_misses: s.budget_misses.get("inference").copied().unwrap_or(0),
            end_to_end_misses: s.budget_misses.get("end_to_end").copied().unwrap_or(0),
            adaptation: s.adaptation.clone().unwrap_or_default(),
        })
    }
}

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
        "| pair | inference p50 µs off / on | p99 | p99.9 | max | inference misses | end-to-end p99 µs | end-to-end misses | model / approaches | refits (median s) | dropped | steps during refits | their p99 / max µs | p99 on / off |"
    );
    println!("|---:|---|---|---|---|---|---|---|---|---|---:|---:|---|---:|");
    let steal0 = steal_ticks();
    let mut ratios = Vec::new();
    let mut during_p99 = Vec::new();
    for pair in 0..args.pairs {
        let mut runs = Vec::new();
        for (i, adapt) in [false, true].into_iter().enumerate() {
            cfg.infer.adapt = adapt;
            cfg.prefix = format!("si_adapt_bench_{}_{pair}_{i}", std::process::id());
            let s: RunSummary = run_iox(&cfg, &exe)
                .with_context(|| format!("run {} with adapt {adapt}", pair + 1))?
                .summary;
            anyhow::ensure!(
                s.lost == 0,
                "run {} with adapt {adapt} lost {} poses",
                pair + 1,
                s.lost
            );
            runs.push(PairRun::from_summary(&s)?);
        }
        let (off, on) = (&runs[0], &runs[1]);
        let a = &on.adaptation;
        let during = a
            .inference_during_refits
            .context("the run with adapt on reports no steps during refits")?;
        let ratio = on.inference.p99 / off.inference.p99;
        ratios.push(ratio);
        during_p99.push(during.p99);
        let both = |f: fn(&PairRun) -> f64| format!("{:.1} / {:.1}", f(off), f(on));
        let misses = |f: fn(&PairRun) -> u64| format!("{} / {}", f(off), f(on));
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | v{} / {} | {} ({:.2}) | {} | {} | {:.1} / {:.1} | {ratio:.2} |",
            pair + 1,
            both(|r| r.inference.p50),
            both(|r| r.inference.p99),
            both(|r| r.inference.p999),
            both(|r| r.inference.max),
            misses(|r| r.inference_misses),
            both(|r| r.end_to_end.p99),
            misses(|r| r.end_to_end_misses),
            a.model_version,
            a.approaches,
            a.refits,
            a.refit_median_s,
            a.dropped_observations,
            during.count,
            during.p99,
            during.max,
        );
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let worst_during = during_p99.iter().copied().fold(0.0, f64::max);
    println!();
    println!(
        "Inference p99 with adaptation on / off, median over the pairs: {:.2}; over the steps that overlapped a refit, p99 at most {worst_during:.1} µs; the budget is {} µs at p{}. {} poses per run ({} reaches) at {} Hz, both runs of a pair back to back; steal {} over the runs.",
        median(ratios),
        budget.value_us,
        budget.percentile,
        rows,
        args.reaches,
        args.rate,
        steal_percent(steal0, steal_ticks()).map_or("unknown".into(), |s| format!("{s:.1} %")),
    );
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
