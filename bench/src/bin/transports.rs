//! The transport comparison: the same four-process pipeline (same messages, same
//! per-pose compute, same rate and duration) over (a) iceoryx2 in each wait mode, (b) Unix
//! domain sockets and (c) TCP on loopback, beside (d) the floors: bare ping-pongs of one
//! HandPose over iceoryx2 (busy-polling; event wake-ups) and over a Unix domain socket.
//! Configurations run interleaved within one invocation, rate by rate, so every ratio
//! compares measurements taken minutes apart at most, under the same load.
//!
//! Each round also runs the bare four-process iceoryx2 chain (source → relay → relay →
//! sink, `bench/src/chain.rs`) with yielding, event and spinning waits, the like-for-like
//! floor of the pipeline, and reports pipeline / chain for p50 and p99 in that round; every
//! row carries the host's steal time over its run. The default mode runs twice per round:
//! with the chain's priority order and with one priority for all stages.
//!
//!     cargo build --release --workspace
//!     target/release/transports --duration 5 --rates 50,1000,5000 --goals 4
//!     target/release/transports --duration 10 --rates 1000 --goals 4 --repeat 5 \
//!         --modes auto,event,spin,hybrid

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use serde::Serialize;
use shared_intent::services::{PipelineConfig, WaitMode};
use shared_intent_bench::chain::run_chain;
use shared_intent_bench::cpu::{load_average, steal_percent, steal_ticks};
use shared_intent_bench::floor::{run_floor, FloorKind, IoxWait};
use shared_intent_bench::iox_run::{run_iox, service_exe};
use shared_intent_bench::net::Transport;
use shared_intent_bench::socket_run::run_sockets;
use shared_intent_bench::stats::{cell, ratio, Pct};

#[derive(Debug, Parser)]
struct Args {
    /// Seconds per configuration.
    #[arg(long, default_value_t = 5.0)]
    duration: f64,
    /// Pose rates, Hz.
    #[arg(long, value_delimiter = ',', default_value = "50,1000,5000")]
    rates: Vec<f64>,
    /// Goals in the scene.
    #[arg(long, default_value_t = 4)]
    goals: usize,
    /// Predictor of the infer service.
    #[arg(long, default_value = "sdd")]
    method: String,
    /// iceoryx2 wait modes to run.
    #[arg(long, value_delimiter = ',', default_value = "auto,event,spin,hybrid")]
    modes: Vec<WaitMode>,
    /// Rounds of all configurations per rate (each round is complete before the next).
    #[arg(long, default_value_t = 1)]
    repeat: usize,
    /// The shared-intent binary [default: next to this one].
    #[arg(long)]
    exe: Option<PathBuf>,
    /// Also write every measurement as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Leave out the default mode with one priority for every stage, which otherwise runs
    /// right after it (the chain-ordered priorities against the same schedule without).
    #[arg(long)]
    no_one_priority: bool,
    /// Waits of the bare four-process chain (empty: no chain).
    #[arg(long, value_delimiter = ',', default_value = "yield,event,spin")]
    chain_waits: Vec<String>,
}

/// One configuration's result.
#[derive(Debug, Clone, Serialize)]
struct Row {
    rate_hz: f64,
    round: usize,
    config: String,
    /// Poses published (pipelines) or pings (floors).
    samples: u64,
    commands: u64,
    lost: u64,
    /// End to end (pipelines) or one hop = half a round trip (floors), µs.
    latency: Pct,
    /// CPU seconds per process.
    cpu: BTreeMap<String, f64>,
    /// Length of the run the CPU time is divided by, s: nominal (poses / rate) for the
    /// pipelines, whose CPU includes start-up alike for all transports; measured for floors.
    seconds: f64,
    stale: u64,
    /// The host's steal time over this configuration's run, %.
    steal_pct: Option<f64>,
}

impl Row {
    fn cpu_percent(&self) -> String {
        let pct = |s: f64| 100.0 * s / self.seconds.max(1e-9);
        let each: Vec<String> = self
            .cpu
            .values()
            .map(|s| format!("{:.0}", pct(*s)))
            .collect();
        format!(
            "{} ({})",
            cell(pct(self.cpu.values().sum()), 0),
            each.join(" / ")
        )
    }
}

/// The label of the default mode with every stage at one real-time priority: the same
/// schedule without the chain's order (`runtime::scheduling`), run beside it.
const ONE_PRIORITY: &str = "(one priority)";

fn iox_row(
    cfg: &PipelineConfig,
    mode: WaitMode,
    chain_priority: bool,
    rate: f64,
    round: usize,
    exe: &std::path::Path,
) -> anyhow::Result<Row> {
    let mut cfg = cfg.clone();
    cfg.wait.mode = mode;
    cfg.wait.chain_priority = chain_priority;
    cfg.prefix = format!("si_tr_{}_{}_{round}", std::process::id(), rate as u64);
    let run = run_iox(&cfg, exe).with_context(|| format!("iceoryx2 pipeline, wait {mode}"))?;
    let s = &run.summary;
    let e2e = s.stages.get("end_to_end");
    Ok(Row {
        rate_hz: rate,
        round,
        config: if chain_priority {
            format!("iceoryx2 {mode}")
        } else {
            format!("iceoryx2 {mode} {ONE_PRIORITY}")
        },
        samples: s.poses_published,
        commands: s.commands_received,
        lost: s.lost,
        latency: e2e.map_or_else(Pct::default, |l| Pct {
            count: s.commands_received,
            p50: l.p50,
            p99: l.p99,
            p999: l.p999,
            max: l.max,
        }),
        cpu: ["publish", "infer", "blend", "actuate"]
            .iter()
            .map(|r| (order(r), run.cpu.get(*r).map_or(f64::NAN, |c| c.total())))
            .collect(),
        seconds: cfg.publish.poses as f64 / rate,
        stale: s.stale_commands,
        steal_pct: None,
    })
}

/// Keys that sort in pipeline order.
fn order(role: &str) -> String {
    let i = ["publish", "infer", "blend", "actuate", "ping", "pong"]
        .iter()
        .position(|r| *r == role)
        .unwrap_or(9);
    format!("{i}{role}")
}

fn socket_row(
    cfg: &PipelineConfig,
    t: Transport,
    rate: f64,
    round: usize,
    me: &std::path::Path,
) -> anyhow::Result<Row> {
    let run = run_sockets(t, cfg, me).with_context(|| format!("{} pipeline", t.name()))?;
    Ok(Row {
        rate_hz: rate,
        round,
        config: t.name().to_uppercase(),
        samples: run.poses(),
        commands: run.commands(),
        lost: run.poses().saturating_sub(run.commands()),
        latency: run.e2e(),
        cpu: run
            .reports
            .iter()
            .map(|(r, w)| (order(r), w.cpu.total()))
            .collect(),
        seconds: cfg.publish.poses as f64 / rate,
        stale: run.reports.get("blend").map_or(0, |b| b.stale),
        steal_pct: None,
    })
}

fn floor_row(
    kind: FloorKind,
    rate: f64,
    pings: u64,
    round: usize,
    me: &std::path::Path,
) -> anyhow::Result<Row> {
    let f = run_floor(kind, rate, pings, me).with_context(|| format!("floor {}", kind.name()))?;
    Ok(Row {
        rate_hz: rate,
        round,
        config: floor_name(kind),
        samples: f.hop.count,
        commands: f.hop.count,
        lost: 0,
        latency: f.hop,
        cpu: [(order("ping"), f.ping_cpu), (order("pong"), f.pong_cpu)].into(),
        // Measured: a floor's pings wait for their replies, so a stalled pong stretches it.
        seconds: f.seconds,
        stale: 0,
        steal_pct: None,
    })
}

fn floor_name(kind: FloorKind) -> String {
    format!("floor {} (hop)", kind.name())
}

fn chain_row(
    wait: IoxWait,
    rate: f64,
    poses: u64,
    round: usize,
    me: &std::path::Path,
) -> anyhow::Result<Row> {
    let c = run_chain(wait, rate, poses, me).with_context(|| format!("chain {}", wait.name()))?;
    Ok(Row {
        rate_hz: rate,
        round,
        config: chain_name(wait),
        samples: c.sent,
        commands: c.received,
        lost: c.sent.saturating_sub(c.received),
        latency: c.e2e,
        cpu: ["source", "relay 1", "relay 2", "sink"]
            .iter()
            .enumerate()
            .map(|(i, r)| (format!("{i}{r}"), c.cpu[i]))
            .collect(),
        seconds: c.seconds,
        stale: 0,
        steal_pct: None,
    })
}

fn chain_name(wait: IoxWait) -> String {
    format!("chain {} (source → sink)", wait.name())
}

/// Runs one configuration, recording the steal time around it.
fn with_steal(f: impl FnOnce() -> anyhow::Result<Row>) -> anyhow::Result<Row> {
    let before = steal_ticks();
    let mut row = f()?;
    row.steal_pct = steal_percent(before, steal_ticks());
    Ok(row)
}

/// The median of finite values (NaN when there are none).
fn median(mut xs: Vec<f64>) -> f64 {
    xs.retain(|x| x.is_finite());
    xs.sort_by(f64::total_cmp);
    match xs.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => xs[n / 2],
        n => 0.5 * (xs[n / 2 - 1] + xs[n / 2]),
    }
}

/// Values per round, ` · `-separated, so repeats stay visible in one cell.
fn per_round(values: impl Iterator<Item = f64>, digits: usize) -> String {
    values
        .map(|v| cell(v, digits))
        .collect::<Vec<_>>()
        .join(" · ")
}

/// The chain wait with the lowest p50 in a round: the like-for-like floor.
fn best_chain<'a>(round: &[&'a Row]) -> Option<&'a Row> {
    round
        .iter()
        .copied()
        .filter(|r| r.config.starts_with("chain") && r.latency.count > 0)
        .min_by(|a, b| a.latency.p50.total_cmp(&b.latency.p50))
}

/// Every configuration, one row, its rounds side by side.
fn table(configs: &[String], rounds: &[Vec<&Row>]) -> String {
    let mut s = String::from(
        "| configuration | p50 µs per round | p99 µs per round | p99.9 µs (median) | lost | stale | CPU % of a core (median round; per process) |\n|---|---|---|---|---|---|---|\n",
    );
    for c in configs {
        let rows: Vec<&Row> = rounds
            .iter()
            .filter_map(|r| r.iter().copied().find(|x| &x.config == c))
            .collect();
        let mid = rows.get(rows.len() / 2);
        let _ = writeln!(
            s,
            "| {c} | {} | {} | {} | {} | {} | {} |",
            per_round(rows.iter().map(|r| r.latency.p50), 1),
            per_round(rows.iter().map(|r| r.latency.p99), 1),
            cell(median(rows.iter().map(|r| r.latency.p999).collect()), 1),
            rows.iter().map(|r| r.lost).sum::<u64>(),
            rows.iter().map(|r| r.stale).sum::<u64>(),
            mid.map_or("-".into(), |r| r.cpu_percent())
        );
    }
    s
}

/// Each pipeline against the floors, as the median over rounds of the ratio within a round:
/// a ratio is only ever taken between measurements of the same round.
fn ratios(configs: &[String], rounds: &[Vec<&Row>]) -> String {
    let mut s = String::from(
        "| pipeline | p50 / UDS p50 | p99 / UDS p99 | p50 / (3 × iox-spin hop) | p50 / (3 × iox-event hop) | p50 / (3 × UDS hop) | p50 / best chain p50 | p99 / best chain p99 |\n|---|---|---|---|---|---|---|---|\n",
    );
    for c in configs
        .iter()
        .filter(|c| !c.starts_with("floor") && !c.starts_with("chain"))
    {
        let over = |f: &dyn Fn(&[&Row], Pct) -> f64| {
            median(
                rounds
                    .iter()
                    .filter_map(|r| {
                        let me = r.iter().find(|x| &x.config == c)?;
                        Some(f(r, me.latency))
                    })
                    .collect(),
            )
        };
        let get = |r: &[&Row], name: &str| r.iter().find(|x| x.config == name).map(|x| x.latency);
        let hop = |name: &'static str| {
            move |r: &[&Row], p: Pct| get(r, name).map_or(f64::NAN, |h| ratio(p.p50, 3.0 * h.p50))
        };
        let _ = writeln!(
            s,
            "| {c} | {} | {} | {} | {} | {} | {} | {} |",
            cell(
                over(&|r, p| get(r, "UDS").map_or(f64::NAN, |u| ratio(p.p50, u.p50))),
                2
            ),
            cell(
                over(&|r, p| get(r, "UDS").map_or(f64::NAN, |u| ratio(p.p99, u.p99))),
                2
            ),
            cell(over(&hop("floor iox-spin (hop)")), 2),
            cell(over(&hop("floor iox-event (hop)")), 2),
            cell(over(&hop("floor uds (hop)")), 2),
            cell(
                over(&|r, p| best_chain(r).map_or(f64::NAN, |b| ratio(p.p50, b.latency.p50))),
                2
            ),
            cell(
                over(&|r, p| best_chain(r).map_or(f64::NAN, |b| ratio(p.p99, b.latency.p99))),
                2
            ),
        );
    }
    s
}

/// The default wait mode against the bare chain, round by round, with the round's steal:
/// p50 ≤ 0.5 × the best chain's p50 and p99 ≤ that chain's p99, and p99 ≤ 100 µs. Beside
/// them the least any three-hop pipeline can take in that round, three bare spinning hops
/// (the iox-spin floor's p50): where half the chain's p50 lies below it, the first test
/// cannot be passed by any schedule over this transport.
fn default_vs_chain(rounds: &[Vec<&Row>]) -> String {
    let default = format!("iceoryx2 {}", PipelineConfig::default().wait.mode);
    let spin_hop = floor_name(FloorKind::IoxSpin);
    let mut s = format!(
        "| round | steal % (round mean) | {default} p50 / p99 µs | best chain | chain p50 / p99 µs | p50 ratio | p99 ratio | 3 × bare spinning hop p50 µs | p50 ≤ 0.5 × and p99 ≤ chain | p99 ≤ 100 µs |\n|---|---|---|---|---|---|---|---|---|---|\n"
    );
    for (i, r) in rounds.iter().enumerate() {
        let (Some(me), Some(best)) = (r.iter().find(|x| x.config == default), best_chain(r)) else {
            continue;
        };
        let steal = median(r.iter().filter_map(|x| x.steal_pct).collect());
        let floor = r
            .iter()
            .find(|x| x.config == spin_hop)
            .map_or(f64::NAN, |x| 3.0 * x.latency.p50);
        let (p, b) = (me.latency, best.latency);
        let yes = |ok: bool| if ok { "yes" } else { "no" };
        let _ = writeln!(
            s,
            "| {} | {} | {} / {} | {} | {} / {} | {} | {} | {} | {} | {} |",
            i + 1,
            cell(steal, 1),
            cell(p.p50, 1),
            cell(p.p99, 1),
            best.config,
            cell(b.p50, 1),
            cell(b.p99, 1),
            cell(ratio(p.p50, b.p50), 2),
            cell(ratio(p.p99, b.p99), 2),
            cell(floor, 1),
            yes(p.p50 <= 0.5 * b.p50 && p.p99 <= b.p99),
            yes(p.p99 <= 100.0)
        );
    }
    s
}

fn main() -> anyhow::Result<()> {
    if let Some(code) = shared_intent_bench::worker_dispatch() {
        std::process::exit(code);
    }
    let args = Args::parse();
    anyhow::ensure!(
        args.duration.is_finite() && args.duration > 0.0,
        "--duration must be positive"
    );
    anyhow::ensure!(
        args.rates
            .iter()
            .all(|r| r.is_finite() && *r > 0.0 && *r <= 20_000.0),
        "--rates must lie in (0, 20000] Hz"
    );
    let chain_waits = args
        .chain_waits
        .iter()
        .filter(|w| !w.is_empty())
        .map(|w| IoxWait::parse(w))
        .collect::<anyhow::Result<Vec<_>>>()
        .context("--chain-waits")?;
    let exe = service_exe(args.exe.clone())?;
    let me = std::env::current_exe()?;
    let load_before = load_average();
    let mut rows: Vec<Row> = Vec::new();
    for &rate in &args.rates {
        let mut cfg = PipelineConfig {
            rate_hz: rate,
            ..PipelineConfig::default()
        };
        cfg.publish.goal_count = args.goals;
        cfg.publish.poses = (args.duration * rate).round().max(1.0) as u64;
        cfg.publish.wait_for_readers_s = 20.0;
        cfg.infer.method = args.method.clone();
        cfg.validate().context("benchmark configuration")?;
        for round in 0..args.repeat {
            let load = load_average().unwrap_or([f64::NAN; 3]);
            eprintln!(
                "rate {rate} Hz, round {}: load average {:.2}",
                round + 1,
                load[0]
            );
            for &mode in &args.modes {
                eprintln!("  iceoryx2 {mode}");
                rows.push(with_steal(|| iox_row(&cfg, mode, true, rate, round, &exe))?);
                if mode == WaitMode::Auto && !args.no_one_priority {
                    eprintln!("  iceoryx2 {mode} {ONE_PRIORITY}");
                    rows.push(with_steal(|| {
                        iox_row(&cfg, mode, false, rate, round, &exe)
                    })?);
                }
            }
            for &wait in &chain_waits {
                eprintln!("  chain {}", wait.name());
                let poses = cfg.publish.poses;
                rows.push(with_steal(|| chain_row(wait, rate, poses, round, &me))?);
            }
            for t in [Transport::Uds, Transport::Tcp] {
                eprintln!("  {}", t.name());
                rows.push(with_steal(|| socket_row(&cfg, t, rate, round, &me))?);
            }
            for kind in FloorKind::ALL {
                eprintln!("  floor {}", kind.name());
                let poses = cfg.publish.poses;
                rows.push(with_steal(|| floor_row(kind, rate, poses, round, &me))?);
            }
        }
    }
    let load_after = load_average();
    let mut out = String::new();
    let _ = writeln!(
        out,
        "transports: {} s per configuration, {} goals, method {}, load average before {} after {}\n",
        args.duration,
        args.goals,
        args.method,
        load_before.map_or("?".into(), |l| format!("{:.2}", l[0])),
        load_after.map_or("?".into(), |l| format!("{:.2}", l[0]))
    );
    for &rate in &args.rates {
        let at: Vec<&Row> = rows.iter().filter(|r| r.rate_hz == rate).collect();
        let rounds: Vec<Vec<&Row>> = (0..args.repeat)
            .map(|round| at.iter().copied().filter(|r| r.round == round).collect())
            .collect();
        let mut configs: Vec<String> = Vec::new();
        for r in &at {
            if !configs.contains(&r.config) {
                configs.push(r.config.clone());
            }
        }
        let _ = writeln!(out, "### {rate} Hz\n\n{}", table(&configs, &rounds));
        let _ = writeln!(
            out,
            "Ratios (median over rounds of the ratio within a round):\n\n{}",
            ratios(&configs, &rounds)
        );
        if !chain_waits.is_empty() && args.modes.contains(&PipelineConfig::default().wait.mode) {
            let _ = writeln!(
                out,
                "The default wait mode against the bare chain, round by round:\n\n{}",
                default_vs_chain(&rounds)
            );
        }
    }
    print!("{out}");
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
