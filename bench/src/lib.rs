//! Shared pieces of the benchmarks: the synthetic model the f̂ timings use,
//! the report that generates BENCHMARKS.md, and the machinery of the transport comparison
//! (framing, sockets, the socket services, the floors and the bare chain, per-service CPU of the iceoryx2 run).

pub mod chain;
pub mod child;
pub mod cpu;
pub mod floor;
pub mod folds;
pub mod framing;
pub mod gmr_params;
pub mod iox_run;
pub mod likelihood_form;
pub mod net;
pub mod predictor_timing;
pub mod report;
pub mod scaling_plot;
pub mod socket_run;
pub mod socket_services;
pub mod socket_transport;
pub mod stamp;
pub mod stats;

/// Runs this process as a worker if its arguments say so (a socket service, a pong, or the
/// CPU-measuring wrapper of an iceoryx2 service) and returns the exit code; `None` for a
/// normal start. Call first thing in `main` of every binary that starts workers from itself.
pub fn worker_dispatch() -> Option<i32> {
    if let Some(code) = cpu::wrap_main() {
        return Some(code);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some(socket_run::SOCKET_WORKER) => socket_services::worker_main(&args[1..]),
        Some(floor::PONG_WORKER) => floor::pong_main(&args[1..]),
        Some(chain::CHAIN_WORKER) => chain::worker_main(&args[1..]),
        _ => return None,
    };
    Some(match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{}: {e:#}", args.get(1).map_or("worker", String::as_str));
            1
        }
    })
}
