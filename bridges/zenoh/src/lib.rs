//! The Zenoh edge: the pipeline's messages between two hosts (the app's cargo feature
//! `zenoh` switches this crate in).
//!
//! - [`ZenohLink`]: one Zenoh session of a host and what both directions of its bridge share
//!   (the key prefix, the stamps of the poses this host sent, for the clock estimate).
//! - [`ZenohTransport`]: the runner's [`shared_intent_runtime::Transport`] on that session. Key
//!   `PREFIX/<topic>`, payload the little-endian layout of [`crate::wire`], encoding
//!   `application/octet-stream;shared_intent::<Type>`. Subscriber callbacks (Zenoh's own
//!   threads) decode into a bounded queue per input and wake the runner through a condition
//!   variable, so waiting blocks instead of polling. On arrival each message is judged and
//!   re-stamped onto this host's clock ([`crate::link_clock`]).
//! - Who was refused: [`ZenohLink::log_refused_peers`] names each peer the operator rule
//!   refuses ([`refusals`]); [`init_bridge_log`] says when a TLS handshake failed
//!   ([`handshakes`]).

pub mod handshakes;
// The Zenoh API the app configures its sessions with (`zenoh::Config`), at the pinned version.
pub use zenoh;
mod link;
pub mod link_clock;
mod queue;
pub mod refusals;
mod transport;
pub mod wire;

pub use handshakes::init_bridge_log;
pub use link::{encoding_of, ZenohLink};
pub use transport::{describe, LinkFigures, ZenohTransport};
