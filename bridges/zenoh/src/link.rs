//! One host's Zenoh session and what both directions of its bridge share.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use ipc_types::Topic;
use zenoh::bytes::Encoding;
use zenoh::sample::SampleKind;
use zenoh::Wait;

use super::refusals::RefusedPeers;

use shared_intent_runtime::message::type_name;
use shared_intent_runtime::transport::TransportError;

/// Poses remembered for the clock estimate: a second at 4 kHz, far beyond any round trip.
const SENT_SLOTS: usize = 4096;

/// The stamps of the poses this host sent, by `seq`: when the answering command comes back,
/// its round trip gives the clock offset. Written by the outgoing direction, read by the
/// incoming one on another thread; atomics, so neither takes a lock.
pub struct SentStamps {
    seq: Vec<AtomicU64>,
    stamp: Vec<AtomicU64>,
}

impl SentStamps {
    fn new() -> Self {
        Self {
            seq: (0..SENT_SLOTS).map(|_| AtomicU64::new(u64::MAX)).collect(),
            stamp: (0..SENT_SLOTS).map(|_| AtomicU64::new(0)).collect(),
        }
    }

    pub fn record(&self, seq: u64, stamp_ns: u64) {
        let i = (seq % SENT_SLOTS as u64) as usize;
        // Invalidate first so a reader never pairs the new stamp with the old seq.
        self.seq[i].store(u64::MAX, Ordering::Release);
        self.stamp[i].store(stamp_ns, Ordering::Release);
        self.seq[i].store(seq, Ordering::Release);
    }

    pub fn get(&self, seq: u64) -> Option<u64> {
        let i = (seq % SENT_SLOTS as u64) as usize;
        let stamp = self.stamp[i].load(Ordering::Acquire);
        (self.seq[i].load(Ordering::Acquire) == seq).then_some(stamp)
    }
}

/// The Zenoh encoding naming the payload's type: `application/octet-stream;shared_intent::T`.
pub fn encoding_of(topic: Topic) -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(format!("shared_intent::{}", type_name(topic)))
}

/// A host's Zenoh session, shared by the bridge's two directions.
pub struct ZenohLink {
    pub(super) session: zenoh::Session,
    key_prefix: String,
    pub(super) sent: SentStamps,
}

impl ZenohLink {
    /// Opens the session described by `config` (mode, endpoints, TLS: see the bridge's
    /// config); `key_prefix` is the first part of every key, `PREFIX/<topic>`.
    pub fn open(config: zenoh::Config, key_prefix: &str) -> Result<Arc<Self>, TransportError> {
        ipc_types::ServiceNames::new(key_prefix)
            .map_err(|e| TransportError::Setup(format!("invalid Zenoh key prefix: {e}")))?;
        let session = zenoh::open(config)
            .wait()
            .map_err(|e| TransportError::Open {
                what: "the Zenoh session",
                topic: key_prefix.to_string(),
                source: e,
            })?;
        Ok(Arc::new(Self {
            session,
            key_prefix: key_prefix.to_string(),
            sent: SentStamps::new(),
        }))
    }

    /// `PREFIX/<topic>`.
    pub fn key(&self, topic: Topic) -> String {
        format!("{}/{}", self.key_prefix, topic.suffix())
    }

    /// This session's Zenoh id, for logs.
    pub fn id(&self) -> String {
        self.session.zid().to_string()
    }

    /// Logs (stderr) each peer that `operators` — the access-control rule Zenoh enforces,
    /// see the bridge's config — refuses: once per peer, with its certificate's common name,
    /// Zenoh id and address (see [`super::refusals`] for why from link events). Lasts as long
    /// as the session.
    pub fn log_refused_peers(&self, operators: &[String]) -> Result<(), TransportError> {
        let refused = RefusedPeers::new(operators.to_vec());
        self.session
            .info()
            .link_events_listener()
            // The links that opened before this listener did, too.
            .history(true)
            .callback(move |event| {
                if event.kind() != SampleKind::Put {
                    return;
                }
                let l = event.link();
                let line =
                    refused.on_link(&l.zid().to_string(), l.dst().as_str(), l.auth_identifier());
                if let Some(line) = line {
                    eprintln!("{line}");
                }
            })
            .background()
            .wait()
            .map_err(|e| TransportError::Setup(format!("watching the Zenoh links: {e}")))
    }

    /// Closes the session (its links and subscribers) now rather than at drop.
    pub fn close(&self) -> Result<(), TransportError> {
        self.session
            .close()
            .wait()
            .map_err(|e| TransportError::Setup(format!("closing the Zenoh session: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sent_stamps_are_found_by_seq_and_overwritten_slots_are_not_mistaken() {
        let s = SentStamps::new();
        s.record(5, 500);
        assert_eq!(s.get(5), Some(500));
        assert_eq!(s.get(6), None);
        s.record(5 + SENT_SLOTS as u64, 900);
        assert_eq!(s.get(5), None);
        assert_eq!(s.get(5 + SENT_SLOTS as u64), Some(900));
    }

    #[test]
    fn encodings_name_the_type() {
        assert_eq!(
            encoding_of(Topic::HandPose).to_string(),
            "application/octet-stream;shared_intent::HandPose"
        );
    }
}
