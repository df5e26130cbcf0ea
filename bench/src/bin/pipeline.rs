//! The whole pipeline, once per wait strategy, on this machine: end-to-end and per-hop
//! latency, losses, budget misses and the CPU the four services burn. Prints a markdown
//! table (the figures of BENCHMARKS.md, pipeline section) and optionally the raw JSON.
//!
//!     cargo build --release --workspace
//!     target/release/pipeline --duration 10 --rate 1000 --goals 4

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use shared_intent::services::orchestrate::RunSummary;
use shared_intent::services::{PipelineConfig, WaitMode};
use shared_intent_bench::iox_run::{run_iox, service_exe};

#[derive(Debug, Parser)]
struct Args {
    /// Seconds per run.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    /// Pose rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Goals in the scene.
    #[arg(long, default_value_t = 4)]
    goals: usize,
    /// Predictor.
    #[arg(long, default_value = "sdd")]
    method: String,
    /// Wait modes to compare, in order.
    #[arg(long, value_delimiter = ',', default_value = "event,spin,hybrid")]
    modes: Vec<WaitMode>,
    /// Runs per mode (the table shows each run).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Also write every run's full JSON summary here.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn main() -> anyhow::Result<()> {
    if let Some(code) = shared_intent_bench::worker_dispatch() {
        std::process::exit(code);
    }
    let args = Args::parse();
    let exe = service_exe(args.exe)?;
    let mut cfg = PipelineConfig {
        rate_hz: args.rate,
        ..PipelineConfig::default()
    };
    cfg.publish.goal_count = args.goals;
    cfg.publish.poses = (args.duration * args.rate).round() as u64;
    cfg.publish.wait_for_readers_s = 20.0;
    cfg.infer.method = args.method.clone();
    let mut all: Vec<RunSummary> = Vec::new();
    println!(
        "| wait | run | poses | lost | out of order | e2e p50 µs | e2e p99 µs | e2e p99.9 µs | e2e max µs | inference p50/p99 µs | pose→infer p99 µs | infer→blend p99 µs | blend→actuate p99 µs | e2e budget misses | stale | CPU % of a core (publish / infer / blend / actuate) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for mode in &args.modes {
        for run in 0..args.repeat {
            cfg.wait.mode = *mode;
            cfg.prefix = format!("si_bench_{}_{}", std::process::id(), all.len());
            let iox = run_iox(&cfg, &exe).with_context(|| format!("run with wait {mode}"))?;
            let s = iox.summary;
            let per: Vec<String> = ["publish", "infer", "blend", "actuate"]
                .iter()
                .map(|r| {
                    iox.cpu.get(*r).map_or("?".into(), |c| {
                        format!("{:.0}", 100.0 * c.total() / s.seconds.max(1e-9))
                    })
                })
                .collect();
            let st = |k: &str| s.stages.get(k).copied();
            let p = |k: &str, f: fn(&shared_intent::runtime::latency::LatencySummary) -> f64| {
                st(k).map_or("-".to_string(), |l| format!("{:.1}", f(&l)))
            };
            println!(
                "| {mode} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} | {} | {} | {} | {} | {:.0} ({}) |",
                run + 1,
                s.poses_published,
                s.lost,
                s.out_of_order,
                p("end_to_end", |l| l.p50),
                p("end_to_end", |l| l.p99),
                p("end_to_end", |l| l.p999),
                p("end_to_end", |l| l.max),
                p("inference", |l| l.p50),
                p("inference", |l| l.p99),
                p("pose_to_infer", |l| l.p99),
                p("infer_to_blend", |l| l.p99),
                p("blend_to_actuate", |l| l.p99),
                s.budget_misses.get("end_to_end").copied().unwrap_or(0),
                s.stale_commands,
                100.0 * s.cpu_seconds / s.seconds.max(1e-9),
                per.join(" / "),
            );
            all.push(s);
        }
    }
    if let Some(path) = args.json {
        std::fs::write(&path, serde_json::to_string_pretty(&all)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
