//! The Foxglove side of the view: the WebSocket server and its channels.
//!
//! | topic | schema (encoding) | what |
//! | --- | --- | --- |
//! | `/scene` | `foxglove.SceneUpdate` (protobuf) | goals, hand, robot, arrows, paths: see [`super::scene`] |
//! | `/intent` | `shared_intent.IntentFrame` (JSON) | posterior, confidence, α, best goal, per frame |
//! | `/stats` | `shared_intent.ViewStats` (JSON) | counts and latencies, once a second |
//! | `/log` | `foxglove.Log` (protobuf) | a line per refused input and per notable event |
//! | `/field` | `foxglove.SceneUpdate` (protobuf) | the model's field: see [`super::field`]; sent when a client subscribes and when the goal set changes |
//!
//! Slow clients: [`foxglove::Channel::log`] never blocks. The SDK queues each client's data
//! messages in a bounded queue ([`BACKLOG`] messages here) and, when it is full, drops the
//! oldest to make room; so a client that stops reading loses frames, and the stage (and so
//! the pipeline, which never waits on the view) goes on at its pace.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use foxglove::schemas::{Log, SceneUpdate};
use foxglove::{Channel, ChannelBuilder, Context, RawChannel, Schema, WebSocketServerHandle};

/// Data messages queued per client before the oldest are dropped. At 30 frames/s with four
/// channels this is a few seconds of frames: enough to ride out a hiccup, small enough
/// that a stalled client costs a bounded amount of memory (and sees current frames, not old
/// ones, when it reads again).
pub const BACKLOG: usize = 256;

/// Topic names.
pub const SCENE: &str = "/scene";
pub const INTENT: &str = "/intent";
pub const STATS: &str = "/stats";
pub const LOG: &str = "/log";
pub const FIELD: &str = "/field";

/// Schema names of the JSON channels.
pub const INTENT_SCHEMA_NAME: &str = "shared_intent.IntentFrame";
pub const STATS_SCHEMA_NAME: &str = "shared_intent.ViewStats";

/// JSON Schema of the `/intent` messages (what the Plot panel offers as message paths).
pub const INTENT_SCHEMA: &str = r#"{
  "type": "object",
  "title": "shared_intent.IntentFrame",
  "properties": {
    "seq": {"type": "integer", "description": "seq of the pose the intent answers"},
    "goal_set_version": {"type": "integer"},
    "goal_ids": {"type": "array", "items": {"type": "integer"}, "description": "ids of the goals, in the order of probabilities"},
    "probabilities": {"type": "array", "items": {"type": "number"}, "description": "posterior P(G) per goal; sums to 1"},
    "best": {"type": ["integer", "null"], "description": "index of the most probable goal"},
    "best_goal_id": {"type": ["integer", "null"]},
    "confidence": {"type": "number", "description": "P(G*) minus the next most probable"},
    "alpha": {"type": ["number", "null"], "description": "arbitration weight of the latest command"},
    "warming_up": {"type": "boolean"},
    "no_goals": {"type": "boolean"}
  }
}"#;

/// JSON Schema of the `/stats` messages.
pub const STATS_SCHEMA: &str = r#"{
  "type": "object",
  "title": "shared_intent.ViewStats",
  "properties": {
    "elapsed_s": {"type": "number"},
    "intents": {"type": "integer"},
    "commands": {"type": "integer"},
    "intent_rate_hz": {"type": "number"},
    "command_rate_hz": {"type": "number"},
    "missing_intents": {"type": "integer", "description": "gaps in the intents' seq as the view saw them"},
    "missing_commands": {"type": "integer", "description": "gaps in the commands' seq as the view saw them"},
    "stale_commands": {"type": "integer", "description": "commands blend sent with the intent-stale flag"},
    "assisted_commands": {"type": "integer"},
    "safe_stops": {"type": "integer", "description": "silences of the command topic longer than the actuator's command timeout"},
    "refused": {"type": "integer", "description": "messages the view's validation refused"},
    "latency_us": {"type": "object", "description": "p50 and p99 over the last second, from the messages' own stamps"}
  }
}"#;

/// Why the view could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error("creating the channel {topic}: {source}")]
    Channel {
        topic: &'static str,
        #[source]
        source: foxglove::FoxgloveError,
    },
    #[error("serving the Foxglove WebSocket protocol on {addr}: {source}")]
    Bind {
        addr: SocketAddr,
        #[source]
        source: foxglove::FoxgloveError,
    },
}

/// The server and the view's channels, in a context of their own (not the SDK's global one,
/// so nothing else in the process logs to the view's clients).
pub struct Channels {
    pub scene: Channel<SceneUpdate>,
    pub intent: Arc<RawChannel>,
    pub stats: Arc<RawChannel>,
    pub log: Channel<Log>,
    pub field: Channel<SceneUpdate>,
    /// Set when a client subscribes to `/field` (the protocol keeps no last message for a
    /// late joiner, so the field is sent again then).
    field_wanted: Arc<AtomicBool>,
    server: Option<WebSocketServerHandle>,
    /// Kept alive here: the server and the channels hold it only weakly, so with the last
    /// strong reference gone a connecting client would be advertised nothing.
    _context: Arc<Context>,
    /// The address actually bound (the port is chosen by the system for port 0).
    pub addr: SocketAddr,
}

fn json_channel(
    ctx: &Arc<Context>,
    topic: &'static str,
    name: &str,
    schema: &'static str,
) -> Result<Arc<RawChannel>, ServeError> {
    ChannelBuilder::new(topic)
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(name, "jsonschema", schema.as_bytes()))
        .build_raw()
        .map_err(|source| ServeError::Channel { topic, source })
}

/// Notes subscriptions to `/field`.
struct FieldListener(Arc<AtomicBool>);

impl foxglove::websocket::ServerListener for FieldListener {
    fn on_subscribe(
        &self,
        _client: foxglove::websocket::Client,
        channel: foxglove::websocket::ChannelView,
    ) {
        if channel.topic() == FIELD {
            self.0.store(true, Ordering::Relaxed);
        }
    }
}

impl Channels {
    /// Opens the channels and starts serving on `addr`.
    pub fn serve(addr: SocketAddr, name: &str) -> Result<Self, ServeError> {
        let ctx = Context::new();
        let scene = ChannelBuilder::new(SCENE)
            .context(&ctx)
            .build::<SceneUpdate>();
        let log = ChannelBuilder::new(LOG).context(&ctx).build::<Log>();
        let field = ChannelBuilder::new(FIELD)
            .context(&ctx)
            .build::<SceneUpdate>();
        let field_wanted = Arc::new(AtomicBool::new(false));
        let intent = json_channel(&ctx, INTENT, INTENT_SCHEMA_NAME, INTENT_SCHEMA)?;
        let stats = json_channel(&ctx, STATS, STATS_SCHEMA_NAME, STATS_SCHEMA)?;
        let server = foxglove::WebSocketServer::new()
            .context(&ctx)
            .name(name)
            .bind(addr.ip().to_string(), addr.port())
            .message_backlog_size(BACKLOG)
            .listener(Arc::new(FieldListener(field_wanted.clone())))
            .start_blocking()
            .map_err(|source| ServeError::Bind { addr, source })?;
        let bound = SocketAddr::new(addr.ip(), server.port());
        Ok(Self {
            scene,
            intent,
            stats,
            log,
            field,
            field_wanted,
            server: Some(server),
            _context: ctx,
            addr: bound,
        })
    }

    /// Whether a client subscribed to `/field` since the last call.
    pub fn take_field_request(&self) -> bool {
        self.field_wanted.swap(false, Ordering::Relaxed)
    }

    /// Clients connected now.
    pub fn clients(&self) -> usize {
        self.server.as_ref().map_or(0, |s| s.client_count())
    }

    /// Closes the connections (the clients see the server go, not a dead socket).
    pub fn shutdown(&mut self) {
        if let Some(s) = self.server.take() {
            // The handle waits for the client tasks only if asked; a stopping stage does not.
            drop(s.stop());
        }
    }
}

impl Drop for Channels {
    fn drop(&mut self) {
        self.shutdown();
    }
}
