//! The bridge's log subscriber: Zenoh's own warnings on stderr, and a plain line for each
//! refused TLS handshake.
//!
//! A peer without a certificate from `[bridge.tls] ca` (or one that does not trust this
//! host's) never becomes a Zenoh link: the handshake fails inside Zenoh's TLS listener,
//! before any session, link event or admin-space entry exists. The one trace the
//! application can observe is the warning that listener logs through `tracing` (target
//! `zenoh_link_tls`, "…. Hint: increase the system open file limit."), which names the
//! TLS error but not the peer's address (Zenoh formats only the error). So this layer
//! watches for that warning — on its own filter, whatever `RUST_LOG` says — and writes a
//! line that says what happened, rate-limited because a scanner or a retrying peer can fail
//! handshakes many times a second. Matching Zenoh's text ties this to the pinned Zenoh
//! version; `tests/integration/zenoh.rs` fails if a new version changes it.

use std::sync::Mutex;

use tracing::field::{Field, Visit};
use tracing::{Event, Level, Metadata, Subscriber};
use tracing_subscriber::filter::{filter_fn, EnvFilter};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt};

use shared_intent_runtime::clock::monotonic_ns;

/// Zenoh's TLS listener's target (the module path of `zenoh_link_tls::unicast`).
const TARGET: &str = "zenoh_link_tls";
/// How Zenoh's TLS listener ends the warning for a connection it could not accept.
const ACCEPT_FAILED: &str = ". Hint: increase the system open file limit.";
/// After the first refused handshake, at most one line this often, ns.
pub const REPEAT_EVERY_NS: u64 = 10_000_000_000;
/// Longest reason quoted from Zenoh's message, in characters.
const REASON_CHARS: usize = 200;

/// Rate-limited lines about refused TLS handshakes.
#[derive(Debug, Default)]
pub struct HandshakeRefusals {
    state: Mutex<State>,
}

#[derive(Debug, Default)]
struct State {
    last_line_ns: Option<u64>,
    /// Refused since the last line.
    unlogged: u64,
}

impl HandshakeRefusals {
    /// A warning `message` of Zenoh's TLS listener at `now_ns`: the line to log, if it is a
    /// connection it could not accept and the last line is old enough.
    pub fn on_warning(&self, message: &str, now_ns: u64) -> Option<String> {
        let reason = message.strip_suffix(ACCEPT_FAILED)?;
        let reason: String = reason.chars().take(REASON_CHARS).collect();
        let mut s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if s.last_line_ns
            .is_some_and(|t| now_ns < t.saturating_add(REPEAT_EVERY_NS))
        {
            s.unlogged += 1;
            return None;
        }
        let more = match std::mem::take(&mut s.unlogged) {
            0 => String::new(),
            n => format!(" ({n} more since the last such line)"),
        };
        s.last_line_ns = Some(now_ns);
        Some(format!(
            "bridge: refused a TLS connection, its handshake failed ({reason:?}){more}: a peer \
             without a certificate from [bridge.tls] ca, or one that does not trust this \
             host's; Zenoh does not tell the application its address or name"
        ))
    }
}

/// The text of an event's `message` field.
struct MessageOf(String);

impl Visit for MessageOf {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0 = value.to_string();
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            self.0 = format!("{value:?}");
        }
    }
}

impl<S: Subscriber> Layer<S> for HandshakeRefusals {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let mut m = MessageOf(String::new());
        event.record(&mut m);
        if let Some(line) = self.on_warning(&m.0, monotonic_ns()) {
            eprintln!("{line}");
        }
    }
}

fn tls_warning(m: &Metadata<'_>) -> bool {
    *m.level() <= Level::WARN && m.target().starts_with(TARGET)
}

/// Installs the bridge's log subscriber for the process: Zenoh's and its dependencies'
/// events at `RUST_LOG`'s levels (default: warnings) on stderr, and the refused handshakes
/// (see the module doc). Does nothing if a subscriber is already installed.
pub fn init_bridge_log() {
    let env = EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new("warn"));
    let fmt = tracing_subscriber::fmt::layer()
        .with_writer(std::io::stderr)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .with_target(true)
        .with_filter(env);
    let refusals = HandshakeRefusals::default().with_filter(filter_fn(tls_warning));
    let subscriber = tracing_subscriber::registry().with(fmt).with(refusals);
    let _ = tracing::subscriber::set_global_default(subscriber);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_handshake_is_logged_at_once_then_at_most_every_interval_with_a_count() {
        let h = HandshakeRefusals::default();
        let warn = "received fatal alert: UnknownCA. Hint: increase the system open file limit.";
        let first = h.on_warning(warn, 1_000).expect("the first is logged");
        assert!(
            first.contains("UnknownCA") && first.contains("[bridge.tls] ca"),
            "{first}"
        );
        for t in 0..100 {
            assert_eq!(h.on_warning(warn, 2_000 + t), None);
        }
        let later = h.on_warning(warn, 1_000 + REPEAT_EVERY_NS).unwrap();
        assert!(later.contains("100 more"), "{later}");
        // Other warnings of the listener are not handshakes.
        assert_eq!(
            h.on_warning("Error getting client cert common name: x", u64::MAX),
            None
        );
    }
}
