//! The SPD step (one new observation, one step; N = 20, K = 8, d = 3 by default) at 8 to
//! 128 goals in every build of the hot kernels the processor runs — portable, AVX2+FMA (also
//! with every goal's DTW exact, `spd.skip_below = 0`) and AVX-512, the best of which the
//! predictors choose at run time — measured side by side in one run: rounds alternate between the
//! variants, every step's thread CPU time is recorded, and the table gives each variant's
//! median and p99 pooled over the rounds, their ratios, and the targets (≤ 20 µs median at 8
//! goals, ≤ 40 µs at 16 and 64, ≤ 80 µs at 128).
//!
//!     cargo build --release -p shared-intent-bench --bin spd_step
//!     target/release/spd_step            # full: 12 rounds of 4000 steps per point and build
//!     target/release/spd_step --quick    # 3 rounds of 1000 steps (a few seconds)
//!
//! The markdown table goes to stdout with the host's steal time and load during the run;
//! progress to stderr.

use std::sync::Arc;

use clap::Parser;
use glam::DVec3;
use shared_intent::behavior::simd::{isa, limit_isa, Isa};
use shared_intent::behavior::Gmr;
use shared_intent::intent::{Method, SpdConfig};
use shared_intent_bench::cpu::{load_average, steal_percent, steal_ticks};
use shared_intent_bench::gmr_params;
use shared_intent_bench::predictor_timing::{
    hand_path, predictor_with, ring_goals, time_each_step,
};
use shared_intent_bench::stats::{cell, ratio, Lat};

#[derive(Debug, Parser)]
struct Args {
    /// A quick run: 3 rounds of 1000 steps per point and build.
    #[arg(long)]
    quick: bool,
    /// Rounds per point and build (default 12, or 3 with --quick).
    #[arg(long)]
    rounds: Option<usize>,
    /// Individually timed steps per round (default 4000, or 1000 with --quick).
    #[arg(long)]
    steps: Option<usize>,
    /// Goal counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "8,16,64,128")]
    goals: Vec<usize>,
    #[arg(long, default_value_t = 20)]
    window: usize,
    #[arg(long, default_value_t = 8)]
    components: usize,
}

/// The targets for the median step, µs.
fn target_us(goals: usize) -> Option<f64> {
    match goals {
        8 => Some(20.0),
        16 | 64 => Some(40.0),
        128 => Some(80.0),
        _ => None,
    }
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let rounds = args
        .rounds
        .unwrap_or(if args.quick { 3 } else { 12 })
        .max(1);
    let steps = args.steps.unwrap_or(if args.quick { 1000 } else { 4000 });
    let (d, n, k) = (3, args.window, args.components);
    let gmr = Arc::new(Gmr::new(&gmr_params::params(k, d))?);
    let horizon = SpdConfig::default().horizon;
    // The variants to compare (name, the best build allowed, spd.skip_below): the portable
    // build always, the AVX2+FMA one where it runs (with every DTW exact and as the default
    // has it), and the AVX-512 one where that runs (what the predictors then choose).
    limit_isa(Isa::Avx512);
    let skip = SpdConfig::default().skip_below;
    let best = isa();
    let mut builds: Vec<(&str, Isa, f64)> = vec![("portable", Isa::Portable, skip)];
    if best >= Isa::Avx2Fma {
        builds.push(("avx2+fma, every DTW", Isa::Avx2Fma, 0.0));
        builds.push(("avx2+fma", Isa::Avx2Fma, skip));
    } else {
        eprintln!("this processor lacks AVX2 or FMA: only the portable build is measured");
        builds.push(("portable, every DTW", Isa::Portable, 0.0));
    }
    if best >= Isa::Avx512 {
        builds.push(("avx-512", Isa::Avx512, skip));
    }
    let mut lat: Vec<Vec<Lat>> = args
        .goals
        .iter()
        .map(|_| builds.iter().map(|_| Lat::new()).collect())
        .collect();
    let steal0 = steal_ticks();
    let t0 = std::time::Instant::now();
    for round in 0..rounds {
        eprintln!("round {}/{rounds}", round + 1);
        for (gi, &g) in args.goals.iter().enumerate() {
            let goals = ring_goals(g, 30.0, d);
            let path = hand_path(&gmr, DVec3::new(45.0, -40.0, 10.0), goals[0], 3.0, d, 4000);
            // Alternate which build goes first, so neither always follows the other.
            for bi in 0..builds.len() {
                let bi = (bi + round) % builds.len();
                let (_, build, skip_below) = builds[bi];
                limit_isa(build);
                let mut p = predictor_with(Method::Spd, gmr.clone(), n, horizon, &goals, |c| {
                    c.spd.skip_below = skip_below;
                });
                time_each_step(p.as_mut(), &path, n, steps, &mut lat[gi][bi]);
            }
        }
    }
    limit_isa(Isa::Avx512);
    let steal = steal_percent(steal0, steal_ticks());
    let load = load_average().map(|l| l[0]);
    println!(
        "SPD steady step, N = {n}, K = {k}, d = {d}, thread CPU time per step, {rounds} rounds \
         × {steps} steps per point and build, builds alternating; steal {} %, load {} \
         (1 min), {:.0} s",
        steal.map_or("-".into(), |s| cell(s, 1)),
        load.map_or("-".into(), |l| cell(l, 2)),
        t0.elapsed().as_secs_f64()
    );
    println!();
    println!(
        "| goals | build | median µs | p99 µs | median / portable | median / every DTW | target | met |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    for (gi, &g) in args.goals.iter().enumerate() {
        let base = lat[gi][0].summary().p50;
        let exact = lat[gi][1].summary().p50;
        for (bi, (name, _, _)) in builds.iter().enumerate() {
            let s = lat[gi][bi].summary();
            let target = target_us(g);
            println!(
                "| {g} | {name} | {} | {} | {} | {} | {} | {} |",
                cell(s.p50, 1),
                cell(s.p99, 1),
                cell(ratio(s.p50, base), 2),
                cell(ratio(s.p50, exact), 2),
                target.map_or("-".into(), |t| format!("≤ {t:.0}")),
                target.map_or("-", |t| if s.p50 <= t { "yes" } else { "no" }),
            );
        }
    }
    Ok(())
}
