//! `shared-intent-fault-proxy`: the testkit's TCP fault relay as a command-line tool, to put
//! a bad network between the two bridges by hand or in a benchmark script.
//!
//!     shared-intent-fault-proxy --listen 127.0.0.1:7448 --upstream 127.0.0.1:7447 \
//!         --delay-ms 20 --stall-after-s 10 --stall-for-s 2

use std::net::ToSocketAddrs;
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Parser;
use shared_intent_testkit::fault_proxy::FaultProxy;

/// Relays TCP connections with added delay, jitter and optional stalls.
#[derive(Debug, Parser)]
#[command(name = "shared-intent-fault-proxy", version, about)]
struct Args {
    /// Address to listen on.
    #[arg(long, default_value = "127.0.0.1:7448")]
    listen: String,
    /// Address every connection is relayed to.
    #[arg(long, default_value = "127.0.0.1:7447")]
    upstream: String,
    /// Added one-way delay, ms.
    #[arg(long, default_value_t = 0)]
    delay_ms: u64,
    /// Added random delay on top, up to this many ms (uniform), order kept.
    #[arg(long, default_value_t = 0)]
    jitter_ms: u64,
    /// Stall the link this many seconds after start (then every --stall-every-s).
    #[arg(long)]
    stall_after_s: Option<f64>,
    /// How long each stall lasts, s.
    #[arg(long, default_value_t = 2.0)]
    stall_for_s: f64,
    /// Repeat the stall this often, s (once if absent).
    #[arg(long)]
    stall_every_s: Option<f64>,
    /// Run this long, s (until killed if absent).
    #[arg(long)]
    duration_s: Option<f64>,
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    let upstream = a
        .upstream
        .to_socket_addrs()
        .with_context(|| format!("--upstream {}", a.upstream))?
        .next()
        .with_context(|| format!("--upstream {} resolves to nothing", a.upstream))?;
    let secs = |name: &str, s: f64| -> anyhow::Result<Duration> {
        anyhow::ensure!(
            s.is_finite() && s >= 0.0,
            "--{name} must be a non-negative number, got {s}"
        );
        Ok(Duration::from_secs_f64(s))
    };
    let proxy = FaultProxy::start(&a.listen, upstream)
        .with_context(|| format!("cannot listen on {}", a.listen))?;
    proxy.faults.set_delay(
        Duration::from_millis(a.delay_ms),
        Duration::from_millis(a.jitter_ms),
    );
    eprintln!(
        "fault proxy: {} → {upstream}, delay {} ms + jitter ≤ {} ms",
        proxy.addr(),
        a.delay_ms,
        a.jitter_ms
    );
    let start = Instant::now();
    let end = a.duration_s.map(|s| secs("duration-s", s)).transpose()?;
    let mut next_stall = a
        .stall_after_s
        .map(|s| secs("stall-after-s", s))
        .transpose()?;
    let stall_for = secs("stall-for-s", a.stall_for_s)?;
    let every = a
        .stall_every_s
        .map(|s| secs("stall-every-s", s))
        .transpose()?;
    loop {
        let t = start.elapsed();
        if end.is_some_and(|e| t >= e) {
            return Ok(());
        }
        if let Some(at) = next_stall.filter(|&at| t >= at) {
            eprintln!(
                "fault proxy: stalled at {:.3} s for {:.3} s",
                t.as_secs_f64(),
                stall_for.as_secs_f64()
            );
            proxy.faults.stall();
            std::thread::sleep(stall_for);
            proxy.faults.resume();
            eprintln!("fault proxy: resumed");
            next_stall = every.map(|e| at + e);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}
