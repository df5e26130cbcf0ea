//! Thread CPU time per f̂ evaluation (K = 8; d = 3 and 2), the same model as the criterion
//! bench `gmr`. On a machine shared with other jobs, wall-clock medians include preemption;
//! CPU time of the measuring thread does not, so the two together bound the true cost.
//!
//! `cargo run --release -p shared-intent-bench --bin gmr_cpu`

use std::hint::black_box;

use glam::DVec3;
use shared_intent::behavior::Gmr;

use shared_intent_bench::gmr_params;

fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn main() -> anyhow::Result<()> {
    let calls = 5_000_000;
    let rounds = 9;
    for d in [3, 2] {
        let g = Gmr::new(&gmr_params::params(8, d))?;
        let x = DVec3::new(12.0, -7.0, 3.0);
        let mut per_call: Vec<f64> = (0..rounds)
            .map(|_| {
                let t = thread_cpu_seconds();
                let mut acc = DVec3::ZERO;
                for _ in 0..calls {
                    acc += g.velocity(black_box(x));
                }
                black_box(acc);
                (thread_cpu_seconds() - t) / calls as f64 * 1e9
            })
            .collect();
        per_call.sort_by(f64::total_cmp);
        println!(
            "gmr velocity K=8 d={d}: CPU time per call median {:.1} ns, min {:.1} ns ({rounds} rounds of {calls} calls)",
            per_call[rounds / 2], per_call[0]
        );
    }
    Ok(())
}
