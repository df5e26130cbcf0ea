//! Generates BENCHMARKS.md: runs every benchmark (or the areas named by `--only`), stores
//! what each printed in `bench/results/`, and writes the document from the stored results.
//!
//!     cargo build --release --workspace --all-features
//!     target/release/report                    # every area, the published run
//!     target/release/report --only model,soak  # rerun two areas, keep the others
//!     target/release/report --quick            # every table's shape in minutes, into target/report-quick/
//!     target/release/report --assemble         # only rewrite BENCHMARKS.md from bench/results/
//!
//! Run it from the repository root (the benchmarks read and write paths relative to it).

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent_bench::report::areas::{select, Area, AREAS};
use shared_intent_bench::report::document::{render, AreaResults};
use shared_intent_bench::report::results::{self, StepResult};
use shared_intent_bench::report::runner::{self, RunPlan};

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
    /// Run nothing: write the document from the stored results.
    #[arg(long)]
    assemble: bool,
    /// List the areas and their commands, and exit.
    #[arg(long)]
    list: bool,
    /// Kill a benchmark that runs longer than this, s.
    #[arg(long, default_value_t = 3600.0)]
    timeout: f64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if !Path::new("bench/Cargo.toml").is_file() {
        bail!("run the report from the repository root (no bench/Cargo.toml here)");
    }
    let quick_root = PathBuf::from("target/report-quick");
    let (results_dir, document, img_dir) = if args.quick {
        (
            quick_root.join("results"),
            quick_root.join("BENCHMARKS.md"),
            quick_root.join("img"),
        )
    } else {
        (
            PathBuf::from("bench/results"),
            PathBuf::from("BENCHMARKS.md"),
            PathBuf::from("docs/img"),
        )
    };
    let plan = RunPlan {
        bin_dir: runner::own_bin_dir()?,
        img_dir,
        scratch_dir: PathBuf::from("target/report-scratch"),
        quick: args.quick,
        timeout: Duration::from_secs_f64(args.timeout),
    };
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
    let mut failures = Vec::new();
    if !args.assemble {
        for area in &chosen {
            for (i, step) in area.steps.iter().enumerate() {
                match runner::run(step, &plan) {
                    Ok(result) => results::write(
                        &results::path_of(&results_dir, area.id, i, step.bin),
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
    let stored = load_all(&results_dir, &plan)?;
    let text = render(&stored);
    std::fs::write(&document, &text).with_context(|| format!("writing {}", document.display()))?;
    eprintln!(
        "report: wrote {} ({} lines)",
        document.display(),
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

/// Every area's stored results. A missing result, or one measured with other arguments than
/// the area now names, is an error: the document never shows a table nobody can reproduce
/// with the command beside it.
fn load_all(dir: &Path, plan: &RunPlan) -> anyhow::Result<Vec<AreaResults<'static>>> {
    AREAS
        .iter()
        .map(|area: &'static Area| {
            let steps = area
                .steps
                .iter()
                .enumerate()
                .map(|(i, step)| {
                    let path = results::path_of(dir, area.id, i, step.bin);
                    let hint = format!(
                        "run `target/release/report{} --only {}`",
                        if plan.quick { " --quick" } else { "" },
                        area.id
                    );
                    let r: StepResult = results::read(&path).with_context(|| hint.clone())?;
                    let now = runner::command_line(step, &runner::arguments(step, plan));
                    if r.provenance.command != now {
                        bail!(
                            "{}: measured with `{}`, but area {} now runs `{now}`; {hint}",
                            path.display(),
                            r.provenance.command,
                            area.id
                        );
                    }
                    Ok(r)
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            Ok(AreaResults { area, steps })
        })
        .collect()
}
