//! The user's workflow around the pipeline: cutting recorded hand poses into
//! demonstrations (`record`) and the terminal view of a running pipeline (`monitor`).
//! Pure logic; the commands in `cli` connect it to the iceoryx2 ports.

pub mod monitor_view;
pub mod segment;
