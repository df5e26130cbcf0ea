//! Shared pieces of the benchmarks: the synthetic model the f̂ timings use, and writing a
//! generated section into BENCHMARKS.md.

pub mod gmr_params;
pub mod section;
