//! Generates BENCHMARKS.md: runs every benchmark (or the areas named by `--only`), stores
//! what each printed in `bench/results/`, and writes the document from the stored results.
//!
//!     cargo build --release --workspace --all-features
//!     target/release/report                    # every area, the published run
//!     target/release/report --only model,soak  # rerun two areas, keep the others
//!     target/release/report --only study --step 3  # rerun one step of one area
//!     target/release/report --quick            # every table's shape in minutes, into target/report-quick/
//!     target/release/report --assemble         # only rewrite BENCHMARKS.md from bench/results/
//!
//! Run it from the repository root (the benchmarks read and write paths relative to it).

use std::path::Path;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent_bench::report::areas::select;
use shared_intent_bench::report::document::render;
use shared_intent_bench::report::results;
use shared_intent_bench::report::runner::{self, RunPlan};
use shared_intent_bench::report::stored;

#[derive(Debug, Parser)]
#[command(about = "Run the benchmarks and generate BENCHMARKS.md from their output")]
struct Args {
    /// Short runs with the published tables' shapes; results and document go to
    /// target/report-quick/ and never replace the published ones.
    #[arg(long)]
    quick: bool,
    /// Only these areas (comma-separated ids; `--list` shows them); the others keep their
    /// stored results.
    #[arg(long)]
    only: Option<String>,
    /// With `--only AREA` (one area): rerun only its step N (1-based, as `--list` orders
    /// them and the results' file names number them); its other steps keep their results.
    #[arg(long, requires = "only")]
    step: Option<usize>,
    /// Run nothing: write the document from the stored results.
    #[arg(long)]
    assemble: bool,
    /// List the areas and their commands, and exit.
    #[arg(long)]
    list: bool,
    /// Kill a benchmark that runs longer than this, s [default: 3600, quick 600].
    #[arg(long)]
    timeout: Option<f64>,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if !Path::new("bench/Cargo.toml").is_file() {
        bail!("run the report from the repository root (no bench/Cargo.toml here)");
    }
    let bin_dir = runner::own_bin_dir()?;
    let mut plan = if args.quick {
        RunPlan::quick(bin_dir)
    } else {
        RunPlan::published(bin_dir)
    };
    if let Some(t) = args.timeout {
        plan.timeout = Duration::from_secs_f64(t);
    }
    let chosen = select(args.only.as_deref()).map_err(anyhow::Error::msg)?;
    if args.list {
        for area in &chosen {
            println!("{}: {}", area.id, area.title);
            for step in area.steps {
                println!(
                    "    {}",
                    runner::command_line(step, &runner::arguments(step, &plan))
                );
            }
        }
        return Ok(());
    }
    if let Some(n) = args.step {
        match chosen.as_slice() {
            [area] if (1..=area.steps.len()).contains(&n) => {}
            [area] => bail!(
                "--step {n}: area `{}` has steps 1..={}",
                area.id,
                area.steps.len()
            ),
            _ => bail!("--step needs exactly one area in --only"),
        }
    }
    let mut failures = Vec::new();
    if !args.assemble {
        for area in &chosen {
            for (i, step) in area.steps.iter().enumerate() {
                if args.step.is_some_and(|n| n != i + 1) {
                    continue;
                }
                match runner::run(step, &plan) {
                    Ok(result) => results::write(
                        &results::path_of(&plan.results_dir, area.id, i, step.bin),
                        &result,
                    )?,
                    Err(e) => {
                        eprintln!("report: {}: {e:#}", area.id);
                        failures.push(format!("{}: {e:#}", area.id));
                    }
                }
            }
        }
    }
    let text = render(&stored(Path::new("."), &plan)?);
    std::fs::write(&plan.document, &text)
        .with_context(|| format!("writing {}", plan.document.display()))?;
    eprintln!(
        "report: wrote {} ({} lines)",
        plan.document.display(),
        text.lines().count()
    );
    if !failures.is_empty() {
        bail!(
            "{} step(s) failed, their stored results (if any) were kept:\n  {}",
            failures.len(),
            failures.join("\n  ")
        );
    }
    Ok(())
}
