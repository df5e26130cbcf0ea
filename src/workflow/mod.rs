//! The user's workflow around the pipeline: cutting recorded hand poses into
//! demonstrations (`record`) and the terminal view of a running pipeline (`monitor`).
//! Pure logic; the `record` and `monitor` stages (`services::record`, `services::monitor`)
//! run it on the runner, which alone receives from the ports.

pub mod monitor_view;
pub mod segment;
