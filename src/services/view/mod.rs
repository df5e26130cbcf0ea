//! The Foxglove live view (cargo feature `view`): the pipeline's topics, read-only, served
//! over the Foxglove WebSocket protocol with the SDK's standard schemas, so the Foxglove app
//! shows the goals, the belief and the blend live without ROS.
//!
//! [`stage`] is the stage on the runner (what it reads, when it sends); [`painter`] builds
//! every channel's messages from what was read, for the live view and for `log --mcap`
//! alike; [`frame`] what it knows between frames and the `/intent` message; [`arm`] the
//! arm's joints and where its base stands; [`scene`] the 3-D picture; [`field`] the model's
//! field; [`stats`] the `/stats` message; [`channels`] the server, the channels and how a
//! slow client is handled. `docs/foxglove.md` walks through what each channel shows.

pub mod arm;
pub mod channels;
pub mod field;
pub mod frame;
pub mod painter;
pub mod scene;
pub mod stage;
pub mod stats;

pub use stage::{ViewOptions, ViewStage};

/// The address served unless `--listen` says otherwise (the app's default connection is
/// ws://localhost:8765).
pub const DEFAULT_LISTEN: &str = "127.0.0.1:8765";
