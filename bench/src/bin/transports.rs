//! The transport comparison of issue 5: the same four-process pipeline (same messages, same
//! per-pose compute, same rate and duration) over (a) iceoryx2 in each wait mode, (b) Unix
//! domain sockets and (c) TCP on loopback, beside (d) the floors: bare ping-pongs of one
//! HandPose over iceoryx2 (busy-polling; event wake-ups) and over a Unix domain socket.
//! Configurations run interleaved within one invocation, rate by rate, so every ratio
//! compares measurements taken minutes apart at most, under the same load.
//!
//! Each round also runs the bare four-process iceoryx2 chain (source → relay → relay →
//! sink, `bench/src/chain.rs`) with yielding, event and spinning waits, the like-for-like
//! floor of the pipeline, and reports pipeline / chain for p50 and p99 in that round; every
//! row carries the host's steal time over its run.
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
    #[arg(long, value_delimiter = ',', default_value = "event,spin,hybrid")]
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

fn iox_row(
    cfg: &PipelineConfig,
    mode: WaitMode,
    rate: f64,
    round: usize,
    exe: &std::path::Path,
) -> anyhow::Result<Row> {
    let mut cfg = cfg.clone();
    cfg.wait.mode = mode;
    cfg.prefix = format!("si_tr_{}_{}_{round}", std::process::id(), rate as u64);
    let run = run_iox(&cfg, exe).with_context(|| format!("iceoryx2 pipeline, wait {mode}"))?;
    let s = &run.summary;
    let e2e = s.stages.get("end_to_end");
    Ok(Row {
        rate_hz: rate,
        round,
        config: format!("iceoryx2 {mode}"),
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
        config: format!("floor {} (hop)", kind.name()),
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

/// Pipeline / bare chain within one round: p50 and p99 against each chain wait, and the
/// issue's test for each pipeline: p50 ≤ 0.5 × the chain's best p50, p99 ≤ that chain's p99.
fn chain_ratios(rows: &[&Row]) -> String {
    let chains: Vec<&Row> = rows
        .iter()
        .copied()
        .filter(|r| r.config.starts_with("chain"))
        .collect();
    if chains.is_empty() {
        return String::new();
    }
    let Some(best) = chains
        .iter()
        .copied()
        .filter(|c| c.latency.count > 0)
        .min_by(|a, b| a.latency.p50.total_cmp(&b.latency.p50))
    else {
        return String::new();
    };
    let mut s = String::from("| pipeline | steal % |");
    for c in &chains {
        let _ = write!(s, " p50 / {0} p50 | p99 / {0} p99 |", c.config);
    }
    s += " p50 ≤ 0.5 × best chain p50 and p99 ≤ its p99 |\n|---|---|";
    s += &"---|---|".repeat(chains.len());
    s += "---|\n";
    for r in rows.iter().filter(|r| r.config.starts_with("iceoryx2")) {
        let p = r.latency;
        let _ = write!(
            s,
            "| {} | {} |",
            r.config,
            r.steal_pct.map_or("?".into(), |x| cell(x, 1))
        );
        for c in &chains {
            let _ = write!(
                s,
                " {} | {} |",
                cell(ratio(p.p50, c.latency.p50), 2),
                cell(ratio(p.p99, c.latency.p99), 2)
            );
        }
        let met = p.p50 <= 0.5 * best.latency.p50 && p.p99 <= best.latency.p99;
        let _ = writeln!(
            s,
            " {} (best: {}) |",
            if met { "met" } else { "not met" },
            best.config
        );
    }
    s
}

fn table(rows: &[&Row]) -> String {
    let mut s = String::from(
        "| configuration | round | steal % | poses / pings | lost | stale | p50 µs | p99 µs | p99.9 µs | max µs | CPU % of a core: total (per process) |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let l = r.latency;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            r.config,
            r.round + 1,
            r.steal_pct.map_or("?".into(), |x| cell(x, 1)),
            r.samples,
            r.lost,
            r.stale,
            cell(l.p50, 1),
            cell(l.p99, 1),
            cell(l.p999, 1),
            cell(l.max, 1),
            r.cpu_percent()
        );
    }
    s
}

/// Ratios within one round at one rate.
fn ratios(rows: &[&Row]) -> String {
    let get = |name: &str| rows.iter().find(|r| r.config == name).map(|r| r.latency);
    let uds = get("UDS");
    let hop_spin = get("floor iox-spin (hop)");
    let hop_event = get("floor iox-event (hop)");
    let hop_uds = get("floor uds (hop)");
    let mut s = String::from(
        "| pipeline | p50 / UDS p50 | p99 / UDS p99 | p50 / (3 × iox-spin hop p50) | p50 / (3 × iox-event hop p50) | p50 / (3 × UDS hop p50) |\n|---|---|---|---|---|---|\n",
    );
    for r in rows
        .iter()
        .filter(|r| !r.config.starts_with("floor") && !r.config.starts_with("chain"))
    {
        let p = r.latency;
        let f = |h: Option<Pct>| h.map_or(f64::NAN, |h| ratio(p.p50, 3.0 * h.p50));
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            r.config,
            cell(uds.map_or(f64::NAN, |u| ratio(p.p50, u.p50)), 2),
            cell(uds.map_or(f64::NAN, |u| ratio(p.p99, u.p99)), 2),
            cell(f(hop_spin), 2),
            cell(f(hop_event), 2),
            cell(f(hop_uds), 2),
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
                rows.push(with_steal(|| iox_row(&cfg, mode, rate, round, &exe))?);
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
        let _ = writeln!(out, "### {rate} Hz\n\n{}", table(&at));
        for round in 0..args.repeat {
            let these: Vec<&Row> = at.iter().copied().filter(|r| r.round == round).collect();
            let _ = writeln!(out, "Ratios, round {}:\n\n{}", round + 1, ratios(&these));
            let chain = chain_ratios(&these);
            if !chain.is_empty() {
                let _ = writeln!(
                    out,
                    "Pipeline / bare chain, round {}:\n\n{chain}",
                    round + 1
                );
            }
        }
    }
    print!("{out}");
    if let Some(path) = &args.json {
        std::fs::write(path, serde_json::to_string_pretty(&rows)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
