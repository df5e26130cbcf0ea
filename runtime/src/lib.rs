//! The stage runtime: one loop for every service, whatever carries its messages.
//!
//! ```text
//!            ┌──────────── runner (runner.rs) ─────────────┐
//!  transport │ receive → validate → screen → seq → latency │ transport
//!  (trait) ─►│ → pacer → Stage::on_message                 │─► (trait)
//!            │ deadlines → Stage::on_deadline              │
//!            │ Stage::process (timed) → outbox → send      │
//!            │ nothing to do: stop? else wait (wait.rs)    │
//!            └─────────────────────────────────────────────┘
//! ```
//!
//! The pipeline's stage graph (each box a process running one stage on this runner; topics
//! under `PREFIX/`):
//!
//! ```text
//!  publish ──hand_pose──► infer ──intent──► blend ──command──► actuate ──robot_state──►
//!     │                     ▲                 ▲ ▲
//!     └──goals (history 1)──┴─────────────────┘ └──hand_pose
//!  record ◄── hand_pose, goals          monitor ◄── goals, intent, command
//! ```
//!
//! Where things go — one place each:
//! - **a new stage**: a type implementing [`Stage`] in `src/services/` (its inputs, outputs
//!   and what it does with one message); run it with [`run`] on any transport. No loop. A
//!   source (a device, a simulated user) also implements [`Source`] and runs with
//!   [`run_source`].
//! - **a new transport**: a type implementing [`Transport`] (open by topic, non-blocking
//!   receive, send, wait): [`iceoryx::IceoryxTransport`] is the model; the benchmark's
//!   sockets (`bench/src/socket_transport.rs`) are another; the Zenoh bridge's crate
//!   (`shared-intent-zenoh`, `bridges/zenoh/`) carries them between hosts in its own byte
//!   layout.
//! - **a stage whose inputs and outputs are on different transports** (a bridge): the
//!   [`crossing::Crossing`] transport routes inputs to one and outputs to the other; freshness
//!   of what crosses a network is judged on arrival (the Zenoh crate's `link_clock`).
//! - **a new predictor**: one file in the core crate's `intent/` and one line in its
//!   registry; the runtime never sees predictors.
//!
//! What the runner owns so that no stage repeats it: validation (the contract's), sequence
//! accounting of the main input, rate-limited bad-input logs ([`bad_input`]), latency
//! histograms with budgets ([`latency`]), per-input wait strategies ([`wait`]: spin, event,
//! the periodic hybrid; [`scheduling`] settles `auto`), declared input deadlines, the count
//! of what it sends on a stage's main outputs ([`OutputSpec`]), the report ([`report`]) and
//! the stop ([`stop::StopToken`], passed in). A stage that produces on a clock is a
//! [`Source`], run by [`run_source`]. A stage's own figures (blend's assisted commands,
//! actuate's robot) are a struct of the stage that it stores in the report when it finishes
//! ([`report::ServiceReport::set_figures`]) and a reader gets back typed
//! ([`report::ServiceReport::figures`]): the runtime knows no stage's figures.
//!
//! Why the runner waits on one input at a time, through that input's listener, rather than
//! on an iceoryx2 `WaitSet` over all of them: every stage has one input whose arrival makes
//! work (the stage names it in [`Stage::wait_for`]); the others (the goal set) are taken as
//! they come on the next round, and the deadlines are the runner's own. A `WaitSet`'s
//! attachment guards borrow the listener and the set, which ties them to one stack frame and
//! a transport-independent runner cannot hold them; and with two or more listeners attached
//! its timed wait was reported to stop blocking (iceoryx2 issue 1680).

pub mod bad_input;
pub mod clock;
pub mod config;
pub mod crossing;
pub mod hdr_log;
pub mod iceoryx;
pub mod latency;
pub mod message;
pub mod report;
pub mod runner;
pub mod scheduling;
pub mod stage;
pub mod stamps;
pub mod stop;
pub mod transport;
pub mod wait;

pub use message::Msg;
pub use runner::{run, run_source, RunError, RunOptions};
pub use stage::{
    AwaitReaders, Ctx, InputSpec, OutputSpec, Since, Source, Stage, StageError, WaitFor,
};
pub use stop::StopToken;
pub use transport::{PortId, Received, Transport, TransportError};
