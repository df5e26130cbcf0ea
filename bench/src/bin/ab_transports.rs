//! Before/after comparison of the whole transports benchmark in one run: alternates the
//! `transports` binary of two builds (each with its own `shared-intent`) round by round, so
//! both see the same machine, and reports per configuration the median p50 and p99 of each
//! side and the ratio after / before, with the host's steal time over the run.
//!
//!     git worktree add /tmp/before <old-commit>
//!     (cd /tmp/before && cargo build --release --workspace)
//!     cargo build --release --workspace
//!     target/release/ab_transports --before /tmp/before/target/release --rounds 5

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent_bench::cpu::{load_average, steal_percent, steal_ticks};
use shared_intent_bench::stats::median_p90;

#[derive(Debug, Parser)]
struct Args {
    /// Directory with the `transports` and `shared-intent` binaries of the old build.
    #[arg(long)]
    before: PathBuf,
    /// The same of the new build [default: next to this binary].
    #[arg(long)]
    after: Option<PathBuf>,
    /// Rounds; each runs both sides once, in alternating order.
    #[arg(long, default_value_t = 5)]
    rounds: usize,
    /// Seconds per configuration.
    #[arg(long, default_value_t = 10.0)]
    duration: f64,
    #[arg(long, default_value = "1000")]
    rates: String,
    #[arg(long, default_value = "event,spin,hybrid,auto")]
    modes: String,
    #[arg(long, default_value_t = 4)]
    goals: usize,
}

/// (config, rate) → per side, the p50s and p99s of each round.
type Samples = BTreeMap<(String, u64), [(Vec<f64>, Vec<f64>); 2]>;

fn run_side(dir: &Path, args: &Args, out: &Path) -> anyhow::Result<Vec<serde_json::Value>> {
    let status = Command::new(dir.join("transports"))
        .args(["--exe", &dir.join("shared-intent").display().to_string()])
        .args(["--duration", &args.duration.to_string()])
        .args(["--rates", &args.rates, "--modes", &args.modes])
        .args(["--goals", &args.goals.to_string()])
        .args(["--json", &out.display().to_string()])
        .stdout(std::process::Stdio::null())
        .status()
        .with_context(|| format!("running {}", dir.join("transports").display()))?;
    if !status.success() {
        bail!("{} failed ({status})", dir.join("transports").display());
    }
    let text =
        std::fs::read_to_string(out).with_context(|| format!("reading {}", out.display()))?;
    serde_json::from_str(&text).with_context(|| format!("parsing {}", out.display()))
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let after = match &args.after {
        Some(a) => a.clone(),
        None => std::env::current_exe()?
            .parent()
            .context("no directory")?
            .to_path_buf(),
    };
    let dirs = [args.before.clone(), after];
    let tmp = std::env::temp_dir().join(format!("ab-transports-{}.json", std::process::id()));
    let mut samples: Samples = BTreeMap::new();
    let load0 = load_average();
    let steal0 = steal_ticks();
    for round in 0..args.rounds {
        // Alternate who goes first, so neither side always follows the other.
        let order = if round % 2 == 0 { [0, 1] } else { [1, 0] };
        for side in order {
            eprintln!("round {} {}", round + 1, ["before", "after"][side]);
            for row in run_side(&dirs[side], &args, &tmp)? {
                let config = row["config"].as_str().unwrap_or("?").to_string();
                let rate = row["rate_hz"].as_f64().unwrap_or(0.0) as u64;
                let (Some(p50), Some(p99)) = (
                    row["latency"]["p50"].as_f64(),
                    row["latency"]["p99"].as_f64(),
                ) else {
                    continue;
                };
                let e = samples.entry((config, rate)).or_default();
                e[side].0.push(p50);
                e[side].1.push(p99);
            }
        }
    }
    let _ = std::fs::remove_file(&tmp);
    let steal = steal_percent(steal0, steal_ticks());
    println!(
        "ab_transports: {} rounds × {} s per configuration, {} goals; load average {:?} → {:?}; host steal over the run {}",
        args.rounds,
        args.duration,
        args.goals,
        load0.map(|l| l[0]),
        load_average().map(|l| l[0]),
        steal.map_or("unknown".into(), |s| format!("{s:.1} %"))
    );
    println!();
    println!("| configuration | rate Hz | before p50 µs | after p50 µs | after/before p50 | before p99 µs | after p99 µs | after/before p99 |");
    println!("|---|---|---|---|---|---|---|---|");
    for ((config, rate), [b, a]) in &mut samples {
        let m = |v: &mut Vec<f64>| median_p90(v).map(|(m, _)| m);
        let (Some(b50), Some(a50), Some(b99), Some(a99)) =
            (m(&mut b.0), m(&mut a.0), m(&mut b.1), m(&mut a.1))
        else {
            continue;
        };
        println!(
            "| {config} | {rate} | {b50:.1} | {a50:.1} | {:.2} | {b99:.1} | {a99:.1} | {:.2} |",
            a50 / b50,
            a99 / b99
        );
    }
    Ok(())
}
