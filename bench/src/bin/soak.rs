//! Soak: the whole pipeline at 1 kHz for ten minutes. Reports each service's resident memory
//! after warm-up and at the end, budget misses, lost and reordered messages, and the
//! end-to-end latency distribution read from the actuator's HDR interval log; draws that
//! distribution; prints the markdown on stdout (the report puts it in BENCHMARKS.md).
//!
//!     cargo build --release --workspace
//!     target/release/soak                     # 600 s at 1 kHz, 4 goals
//!     target/release/soak --duration 60

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use shared_intent::plot::latency::plot_latency;
use shared_intent::plot::latency_input::{read_latency, StageCurve};
use shared_intent::services::orchestrate::run_with;
use shared_intent::services::PipelineConfig;

#[derive(Debug, Parser)]
struct Args {
    /// Seconds of the run.
    #[arg(long, default_value_t = 600.0)]
    duration: f64,
    /// Pose rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Goals in the scene.
    #[arg(long, default_value_t = 4)]
    goals: usize,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Where the actuator writes its end-to-end HDR interval log.
    #[arg(long, default_value = "target/soak_end_to_end.hlog")]
    hdr_log: PathBuf,
    /// The latency plot.
    #[arg(long, default_value = "docs/img/soak_latency.png")]
    plot: PathBuf,
}

/// The latency at the first curve point at or above quantile `q`, µs.
fn at_quantile(curve: &StageCurve, q: f64) -> Option<f64> {
    curve.points.iter().find(|p| p.0 >= q).map(|p| p.1)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let exe = shared_intent_bench::iox_run::service_exe(args.exe.clone())?;
    let mut cfg = PipelineConfig {
        rate_hz: args.rate,
        prefix: format!("si_soak_{}", std::process::id()),
        ..PipelineConfig::default()
    };
    cfg.publish.goal_count = args.goals;
    cfg.publish.poses = (args.duration * args.rate).round() as u64;
    cfg.publish.wait_for_readers_s = 20.0;
    let hdr_log = std::env::current_dir()?.join(&args.hdr_log);
    cfg.actuate.hdr_log = Some(hdr_log.clone());
    eprintln!(
        "soak: {} poses at {} Hz ({:.0} s) …",
        cfg.publish.poses, args.rate, args.duration
    );
    let s = run_with(
        &cfg,
        &exe,
        &shared_intent::runtime::StopToken::on_signals()?,
    )
    .context("the soak run")?;

    let (source, curves) = read_latency(&hdr_log, 1.0).context("reading the HDR log")?;
    let e2e = curves
        .iter()
        .find(|c| c.name == "end_to_end")
        .context("no end_to_end stage in the HDR log")?;
    plot_latency(
        std::slice::from_ref(e2e),
        source,
        &format!(
            "end to end, {:.0} s at {} Hz, {} goals",
            s.seconds, args.rate, args.goals
        ),
        &args.plot,
    )?;

    let mut body = format!(
        "{} Hz, {} goals, wait {}, method {}.\n\n",
        args.rate, args.goals, s.wait, s.method
    );
    body += &format!(
        "{:.0} s, {} poses published, {} commands received, lost {}, out of order {}, skipped by infer {}, stale intents {}, safe stops {}, invalid {}; CPU {:.1} s ({:.0} % of one core).\n\n",
        s.seconds, s.poses_published, s.commands_received, s.lost, s.out_of_order, s.skipped,
        s.stale_commands, s.safe_stops, s.invalid_messages, s.cpu_seconds,
        100.0 * s.cpu_seconds / s.seconds.max(1e-9)
    );
    body += "| service | RSS after warm-up KiB | RSS at end KiB | growth KiB | peak KiB |\n|---|---|---|---|---|\n";
    for (role, m) in &s.memory {
        body += &format!(
            "| {role} | {} | {} | {:+} | {} |\n",
            m.start_kib,
            m.end_kib,
            m.growth_kib(),
            m.peak_kib
        );
    }
    body += "\n| stage | count | p50 µs | p99 µs | p99.9 µs | max µs | budget | misses |\n|---|---|---|---|---|---|---|---|\n";
    for (name, l) in &s.stages {
        body += &format!(
            "| {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} µs @ p{} | {} |\n",
            l.count, l.p50, l.p99, l.p999, l.max, l.budget_us, l.budget_percentile, l.misses
        );
    }
    body += "\nEnd-to-end distribution from the HDR interval log (first histogram point at or above each quantile):\n\n| quantile | 0.5 | 0.9 | 0.99 | 0.999 | 0.9999 | max |\n|---|---|---|---|---|---|---|\n| µs |";
    for q in [0.5, 0.9, 0.99, 0.999, 0.9999] {
        body += &at_quantile(e2e, q).map_or(" – |".to_string(), |v| format!(" {v:.1} |"));
    }
    body += &format!(" {:.1} |\n", e2e.max.unwrap_or(f64::NAN));
    body += &format!("\n![soak latency]({})\n", args.plot.display());
    let worst = s.memory.values().map(|m| m.growth_kib()).max().unwrap_or(0);
    body += &format!(
        "\nVerdict: largest RSS growth {worst:+} KiB (target ≤ 1024 KiB: {}), lost {} (target 0: {}).\n",
        if worst <= 1024 { "met" } else { "NOT met" },
        s.lost,
        if s.lost == 0 { "met" } else { "NOT met" }
    );
    print!("{body}");
    Ok(())
}
