//! The pipeline's own transport: iceoryx2 zero-copy shared memory on one host.
//!
//! [`ports`] holds the typed iceoryx2 ports (a publisher that notifies its topic's event
//! service after each send, a subscriber with an optional listener), [`transport`] puts them
//! behind the runner's [`crate::Transport`], [`cleanup`] and [`stuck_services`]
//! remove what crashed runs of one prefix left.

/// The iceoryx2 service flavour of the pipeline: inter-process, single-threaded ports.
pub type Ipc = iceoryx2::prelude::ipc::Service;

pub mod cleanup;
pub mod ports;
pub mod stuck_services;
pub mod transport;

pub use transport::IceoryxTransport;
