//! A steady stream of SPD steps at the target point (16 goals, N = 20, K = 8,
//! d = 3), for a profiler to sample:
//!
//!     cargo build --release -p shared-intent-bench --bin spd_profile
//!     perf record -F 4999 -g -o /tmp/spd.data target/release/spd_profile --seconds 5
//!     perf report -i /tmp/spd.data --no-children --percent-limit 1 --stdio
//!
//! Prints the per-step CPU time it measured, so a kernel change can be compared before/after.

use std::sync::Arc;

use clap::Parser;
use glam::DVec3;
use shared_intent::behavior::Gmr;
use shared_intent::intent::{Method, SpdConfig};
use shared_intent_bench::gmr_params;
use shared_intent_bench::predictor_timing::{
    hand_path, predictor, ring_goals, time_steps, StepKind,
};

#[derive(Debug, Parser)]
struct Args {
    /// CPU seconds to run.
    #[arg(long, default_value_t = 5.0)]
    seconds: f64,
    #[arg(long, default_value_t = 16)]
    goals: usize,
    #[arg(long, default_value_t = 20)]
    window: usize,
    #[arg(long, default_value_t = 8)]
    components: usize,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let gmr = Arc::new(Gmr::new(&gmr_params::params(args.components, 3))?);
    let goals = ring_goals(args.goals, 30.0, 3);
    let path = hand_path(&gmr, DVec3::new(45.0, -40.0, 10.0), goals[0], 3.0, 3, 4000);
    let mut p = predictor(
        Method::Spd,
        gmr,
        args.window,
        SpdConfig::default().horizon,
        &goals,
    );
    let (probe, _) = time_steps(p.as_mut(), &path, args.window, StepKind::Steady, 1, 100);
    let samples = 20;
    let steps = ((args.seconds * 1e6 / probe) as usize / samples).max(1);
    let (med, p90) = time_steps(
        p.as_mut(),
        &path,
        args.window,
        StepKind::Steady,
        samples,
        steps,
    );
    println!(
        "SPD steady step, {} goals, N = {}, K = {}, d = 3: median {med:.1} µs, p90 {p90:.1} µs ({samples} samples of {steps} steps)",
        args.goals, args.window, args.components
    );
    Ok(())
}
