//! The Foxglove view's cost to the pipeline: the same `shared-intent run` without a view,
//! with `--view` and a Foxglove client reading every channel, and with a client that stops
//! reading for a while, the three in turn in each repeat (so drift on the machine falls on
//! all three). Prints a markdown table: the pipeline's end-to-end latency and losses from
//! `run --json`, the view's own CPU (its summary line), and the frames the client decoded.
//!
//! The client is Foxglove's own protocol package in Node (`tests/peers/foxglove/client.mjs`;
//! `npm ci` in that directory installs it). The binary must be built with the feature:
//!
//!     cargo build --release --workspace --all-features
//!     target/release/view --duration 10 --rate 1000 --goals 4 --repeat 3

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use anyhow::{bail, Context};
use clap::Parser;
use serde_json::Value;
use shared_intent_bench::iox_run::service_exe;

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
    /// Frames per second of the view.
    #[arg(long, default_value_t = 30.0)]
    view_rate: f64,
    /// Seconds the stalled client stops reading (from 1 s after its first message).
    #[arg(long, default_value_t = 5.0)]
    stall: f64,
    /// Rounds of the three conditions.
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Node.js.
    #[arg(long, default_value = "node")]
    node: String,
    /// The client script (run from the repository root).
    #[arg(long, default_value = "tests/peers/foxglove/client.mjs")]
    client: PathBuf,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Condition {
    NoView,
    Reading,
    Stalled,
}

impl Condition {
    fn name(self, stall: f64) -> String {
        match self {
            Condition::NoView => "no view".into(),
            Condition::Reading => "view, client reading".into(),
            Condition::Stalled => format!("view, client stalled {stall} s"),
        }
    }
}

/// What one run gave.
struct Outcome {
    report: Value,
    /// The view's summary line, when there was a view.
    view_line: Option<String>,
    /// Scene frames the client decoded.
    frames: Option<usize>,
}

fn run_once(args: &Args, exe: &PathBuf, cond: Condition, n: usize) -> anyhow::Result<Outcome> {
    let prefix = format!("si_bench_view_{}_{n}", std::process::id());
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--json", "--prefix", &prefix])
        .arg("--duration")
        .arg(args.duration.to_string())
        .arg("--rate")
        .arg(args.rate.to_string())
        .arg("--goals")
        .arg(args.goals.to_string());
    if cond != Condition::NoView {
        cmd.args(["--view", "--listen", "127.0.0.1:0"])
            .arg("--view-rate")
            .arg(args.view_rate.to_string());
    }
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting {}", exe.display()))?;
    let stderr = child.stderr.take().context("no stderr")?;
    let (tx, rx) = mpsc::channel::<String>();
    let reader = std::thread::spawn(move || {
        let mut view_line = None;
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if let Some(at) = line.find("ws://") {
                let url: String = line[at..]
                    .chars()
                    .take_while(|c| !c.is_whitespace())
                    .collect();
                let _ = tx.send(url);
            }
            if line.starts_with("view: ") && line.contains("CPU") {
                view_line = Some(line);
            }
        }
        view_line
    });
    let mut frames = None;
    if cond != Condition::NoView {
        let url = match rx.recv_timeout(Duration::from_secs(60)) {
            Ok(u) => u,
            Err(_) => {
                let _ = child.kill();
                bail!("the view never said where it serves");
            }
        };
        // The client listens for most of the run and ends before it does.
        let listen = (args.duration - 2.0).max(1.0);
        let mut c = Command::new(&args.node);
        c.arg(&args.client).arg(&url).arg(listen.to_string());
        if cond == Condition::Stalled {
            c.arg("1").arg(args.stall.to_string());
        }
        let out = c
            .stdin(Stdio::null())
            .stderr(Stdio::inherit())
            .output()
            .with_context(|| format!("running {} {}", args.node, args.client.display()))?;
        if !out.status.success() {
            let _ = child.kill();
            bail!("the Foxglove client failed ({})", out.status);
        }
        let got: Value = serde_json::from_slice(&out.stdout).context("the client's output")?;
        frames = got["received"]["/scene"].as_array().map(Vec::len);
    }
    let out = child.wait_with_output().context("waiting for run")?;
    let view_line = reader.join().ok().flatten();
    if !out.status.success() {
        bail!("run failed ({})", out.status);
    }
    let report: Value = serde_json::from_slice(&out.stdout).context("run --json")?;
    Ok(Outcome {
        report,
        view_line,
        frames,
    })
}

/// The percentage out of the view's line `… CPU 0.12 s (1.2 % of one core)`.
fn view_cpu_percent(line: &str) -> Option<f64> {
    let open = line.rfind('(')?;
    line[open + 1..].split_whitespace().next()?.parse().ok()
}

fn median(mut xs: Vec<f64>) -> Option<f64> {
    xs.retain(|x| x.is_finite());
    if xs.is_empty() {
        return None;
    }
    xs.sort_by(f64::total_cmp);
    Some(xs[xs.len() / 2])
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let exe = service_exe(args.exe.clone())?;
    if !args.client.is_file() {
        bail!(
            "{} not found: run from the repository root, with `npm ci` done in tests/peers/foxglove",
            args.client.display()
        );
    }
    let conditions = [Condition::NoView, Condition::Reading, Condition::Stalled];
    println!(
        "| condition | run | commands | lost | e2e p50 µs | e2e p99 µs | e2e p99.9 µs | view CPU % of a core | scene frames the client decoded |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    // p99s[condition][round]: NaN where a run gave none, so the rounds stay paired.
    let mut p99s: Vec<Vec<f64>> = vec![Vec::new(); conditions.len()];
    let mut n = 0;
    for round in 0..args.repeat {
        for (k, &cond) in conditions.iter().enumerate() {
            let o = run_once(&args, &exe, cond, n)
                .with_context(|| format!("{} (round {})", cond.name(args.stall), round + 1))?;
            n += 1;
            let r = &o.report;
            let e2e = |q: &str| r["latency_us"]["end_to_end"][q].as_f64();
            let cell = |x: Option<f64>| x.map_or("-".to_string(), |v| format!("{v:.1}"));
            p99s[k].push(e2e("p99").unwrap_or(f64::NAN));
            println!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                cond.name(args.stall),
                round + 1,
                r["commands_received"],
                r["lost"],
                cell(e2e("p50")),
                cell(e2e("p99")),
                cell(e2e("p999")),
                o.view_line
                    .as_deref()
                    .and_then(view_cpu_percent)
                    .map_or("-".into(), |c| format!("{c:.1}")),
                o.frames.map_or("-".into(), |f| f.to_string()),
            );
        }
    }
    println!();
    let base = median(p99s[0].clone());
    for (k, &cond) in conditions.iter().enumerate().skip(1) {
        if let (Some(b), Some(m)) = (base, median(p99s[k].clone())) {
            println!(
                "Median end-to-end p99 with {}: {m:.1} µs, {:+.1} % against no view ({b:.1} µs).  ",
                cond.name(args.stall),
                100.0 * (m - b) / b
            );
        }
        // Side by side: each round's p99 over the no-view p99 of the same round, so the
        // machine's drift between rounds (a baseline p99 from 40 to 240 µs here) cancels.
        let ratios = paired_ratios(&p99s[k], &p99s[0]);
        if let Some(m) = median(ratios.clone()) {
            let each: Vec<String> = ratios.iter().map(|r| format!("{r:.2}")).collect();
            println!(
                "Paired by round, p99 with {} over the same round's without: median ×{m:.2} ({:+.1} %); rounds {}.  ",
                cond.name(args.stall),
                100.0 * (m - 1.0),
                each.join(", ")
            );
        }
    }
    println!(
        "\n{} Hz, {} goals, {} s per run, view at {} frames/s; each round runs the three conditions in turn.",
        args.rate, args.goals, args.duration, args.view_rate
    );
    Ok(())
}

/// `with[i] / without[i]` for every round where both are finite and `without[i]` > 0.
fn paired_ratios(with: &[f64], without: &[f64]) -> Vec<f64> {
    with.iter()
        .zip(without)
        .filter(|(w, b)| w.is_finite() && b.is_finite() && **b > 0.0)
        .map(|(w, b)| w / b)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_each_round_with_its_own_baseline() {
        let r = paired_ratios(&[60.0, f64::NAN, 40.0, 30.0], &[30.0, 50.0, 40.0, 0.0]);
        assert_eq!(r, vec![2.0, 1.0]);
    }

    #[test]
    fn reads_the_view_cpu() {
        let line = "view: 300 frames in 10.0 s, at most 1 client(s) at once, CPU 0.31 s (3.1 % of one core)";
        assert_eq!(view_cpu_percent(line), Some(3.1));
        assert_eq!(median(vec![3.0, 1.0, 2.0]), Some(2.0));
    }
}
