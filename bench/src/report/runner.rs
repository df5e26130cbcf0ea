//! Runs one step: the benchmark binary next to the report binary, its stdout kept as the
//! result, its stderr passed through (progress), with the date, wall time, the host's steal
//! and the load recorded — and, for steps that start pipelines, under the machine-wide
//! pipeline lock so no test or other benchmark runs a pipeline at the same time.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use shared_intent_testkit::pipeline_lock::PipelineLock;

use super::areas::{Output, Step};
use super::results::{Provenance, StepResult};
use crate::cpu::{load_average, steal_percent, steal_ticks};

/// Where a run's results, document, pictures and by-products go, and whether it is the
/// quick run.
#[derive(Clone, Debug)]
pub struct RunPlan {
    /// The directory holding the benchmark binaries (the report binary's own).
    pub bin_dir: PathBuf,
    /// Where each step's result is stored.
    pub results_dir: PathBuf,
    /// The generated document.
    pub document: PathBuf,
    /// Replaces `{img}` in a step's arguments.
    pub img_dir: PathBuf,
    /// Replaces `{scratch}`.
    pub scratch_dir: PathBuf,
    pub quick: bool,
    /// A step that runs longer is killed and reported as failed: a hung benchmark must not
    /// hang the report.
    pub timeout: Duration,
}

impl RunPlan {
    /// The published run, paths relative to the repository root: results in bench/results/,
    /// the document BENCHMARKS.md, pictures in docs/img/.
    pub fn published(bin_dir: PathBuf) -> Self {
        Self {
            bin_dir,
            results_dir: PathBuf::from("bench/results"),
            document: PathBuf::from("BENCHMARKS.md"),
            img_dir: PathBuf::from("docs/img"),
            scratch_dir: PathBuf::from("target/report-scratch"),
            quick: false,
            timeout: Duration::from_secs(3600),
        }
    }

    /// The quick run: everything under target/report-quick/, nothing published replaced.
    pub fn quick(bin_dir: PathBuf) -> Self {
        let root = PathBuf::from("target/report-quick");
        Self {
            bin_dir,
            results_dir: root.join("results"),
            document: root.join("BENCHMARKS.md"),
            img_dir: root.join("img"),
            scratch_dir: PathBuf::from("target/report-scratch"),
            quick: true,
            timeout: Duration::from_secs(600),
        }
    }
}

/// The arguments of `step` in this plan, placeholders filled in.
pub fn arguments(step: &Step, plan: &RunPlan) -> Vec<String> {
    let raw = if plan.quick { step.quick } else { step.full };
    raw.iter()
        .map(|a| {
            a.replace("{img}", &plan.img_dir.to_string_lossy())
                .replace("{scratch}", &plan.scratch_dir.to_string_lossy())
        })
        .collect()
}

/// The command as a user types it from the repository root.
pub fn command_line(step: &Step, args: &[String]) -> String {
    let mut line = format!("target/release/{}", step.bin);
    for a in args {
        line.push(' ');
        line.push_str(a);
    }
    line
}

/// Runs `step` and returns what it printed with how it was measured. A missing binary, a
/// missing Python, a failed or hung benchmark, or empty output is an error naming the step.
pub fn run(step: &Step, plan: &RunPlan) -> anyhow::Result<StepResult> {
    let exe = plan.bin_dir.join(step.bin);
    if !exe.is_file() {
        bail!(
            "{} not found: build every benchmark first (cargo build --release --workspace --all-features)",
            exe.display()
        );
    }
    let mut cmd = Command::new(&exe);
    if step.python {
        let python = std::env::var("SHARED_INTENT_PYTHON").map_err(|_| {
            anyhow::anyhow!(
                "{} needs a Python with numpy: set SHARED_INTENT_PYTHON (bash .ci/run makes one)",
                step.bin
            )
        })?;
        cmd.env("SHARED_INTENT_PYTHON", python);
    }
    for dir in [&plan.img_dir, &plan.scratch_dir] {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let args = arguments(step, plan);
    let command = command_line(step, &args);
    let _lock = if step.pipeline {
        Some(PipelineLock::acquire().context("taking the pipeline lock")?)
    } else {
        None
    };
    eprintln!("report: {command}");
    let (started_utc, load0, steal0, t0) = (
        crate::stamp::utc_minute(),
        load_average(),
        steal_ticks(),
        Instant::now(),
    );
    let mut child = cmd
        .args(&args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting {command}"))?;
    let mut stdout = child.stdout.take().context("the benchmark's stdout")?;
    let reader = std::thread::spawn(move || {
        let mut buf = String::new();
        stdout.read_to_string(&mut buf).map(|_| buf)
    });
    let status = loop {
        if let Some(status) = child
            .try_wait()
            .with_context(|| format!("waiting for {command}"))?
        {
            break status;
        }
        if t0.elapsed() > plan.timeout {
            let _ = child.kill();
            let _ = child.wait();
            bail!(
                "{command}: still running after {:.0} s; killed",
                plan.timeout.as_secs_f64()
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let (steal1, load1) = (steal_ticks(), load_average());
    let out = reader
        .join()
        .map_err(|_| anyhow::anyhow!("{command}: the stdout reader panicked"))?
        .with_context(|| format!("{command}: reading its stdout (not UTF-8?)"))?;
    if !status.success() {
        bail!("{command}: {status}");
    }
    if out.trim().is_empty() {
        bail!("{command}: printed nothing on stdout");
    }
    let body = match step.output {
        Output::Markdown => out,
        Output::Text => format!("```text\n{}\n```\n", out.trim_end()),
    };
    Ok(StepResult {
        provenance: Provenance {
            command,
            started_utc,
            wall_s,
            steal_pct: steal_percent(steal0, steal1),
            load: load0.zip(load1).map(|(a, b)| [a[0], b[0]]),
            machine: super::machine::describe(),
            quick: plan.quick,
        },
        body,
    })
}

/// The directory of the running binary: the benchmarks are built beside it.
pub fn own_bin_dir() -> anyhow::Result<PathBuf> {
    let exe = std::env::current_exe().context("finding the report binary")?;
    exe.parent()
        .map(Path::to_path_buf)
        .context("the report binary has no directory")
}
