//! The benchmark report: runs every benchmark binary, keeps what each printed, and writes
//! BENCHMARKS.md from those results — so every figure in it was printed by the command shown
//! beside it, on the machine and at the time shown, and nothing in it is typed by hand.
//!
//! Layout: [`areas`] is the list of what is measured (one section per area, each a few
//! steps, each a benchmark command with its full and quick arguments); [`runner`] runs a
//! step and records how (date, wall time, the host's steal, load); [`results`] stores each
//! step's output as a file, so areas can be rerun one at a time (`--only`) without losing
//! the others; [`document`] assembles BENCHMARKS.md from the stored results; [`machine`]
//! describes the host.

pub mod areas;
pub mod document;
pub mod machine;
pub mod results;
pub mod runner;
