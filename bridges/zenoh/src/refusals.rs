//! Saying who the operator rule (`[bridge] operators`) refused.
//!
//! Zenoh's access control drops a refused peer's messages silently: it notes the peer at
//! `info` level without its certificate name, and each dropped message at `trace`. So the
//! bridge applies the same rule itself to Zenoh's link events, which carry what an operator
//! wants to read — the peer's Zenoh id, its address and the common name of the certificate
//! it authenticated with — and logs each refused peer once, when its link opens, rather
//! than once per message. Zenoh is the one that enforces the rule; this only reports it, so
//! a mistake here could at worst mislabel a log line, never let a message through.

use std::collections::VecDeque;
use std::sync::{Mutex, MutexGuard};

/// Refused peers remembered for de-duplication. A peer stays connected with one Zenoh id, so
/// this only needs to outnumber the peers refused at once; memory stays bounded however many
/// connect. One that was forgotten and comes back is logged again, which is acceptable.
pub const REMEMBERED: usize = 256;

/// Longest certificate name logged, in characters (X.509's bound on a common name is 64):
/// the name is the peer's to choose, and must not flood or forge log lines.
const NAME_CHARS: usize = 64;

/// The operator rule, and the refused peers already logged.
#[derive(Debug)]
pub struct RefusedPeers {
    operators: Vec<String>,
    logged: Mutex<VecDeque<String>>,
}

/// A poisoned lock means a log call panicked mid-update; the list is still valid.
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// `s` as a quoted, escaped string of at most [`NAME_CHARS`] characters.
fn quoted(s: &str) -> String {
    let mut cut: String = s.chars().take(NAME_CHARS).collect();
    if cut.len() < s.len() {
        cut.push('…');
    }
    format!("{cut:?}")
}

impl RefusedPeers {
    /// Peers whose certificate's common name is not in `operators` are refused.
    pub fn new(operators: Vec<String>) -> Self {
        Self {
            operators,
            logged: Mutex::new(VecDeque::with_capacity(REMEMBERED)),
        }
    }

    /// A link opened to the peer `zid` at `remote` whose certificate names `common_name`
    /// (`None`: no certificate name): the line to log if the rule refuses the peer and it was
    /// not logged yet, else `None`.
    pub fn on_link(&self, zid: &str, remote: &str, common_name: Option<&str>) -> Option<String> {
        if common_name.is_some_and(|n| self.operators.iter().any(|o| o == n)) {
            return None;
        }
        {
            let mut logged = lock(&self.logged);
            if logged.iter().any(|z| z == zid) {
                return None;
            }
            if logged.len() >= REMEMBERED {
                logged.pop_front();
            }
            logged.push_back(zid.to_string());
        }
        let operators: Vec<String> = self.operators.iter().map(|o| quoted(o)).collect();
        let name = match common_name {
            Some(n) => format!("its certificate's common name {}", quoted(n)),
            None => "its certificate has no common name, which".into(),
        };
        Some(format!(
            "bridge: refused peer {} (Zenoh id {zid}): {name} is not among [bridge] operators \
             [{}]; access control drops everything it sends",
            quoted(remote),
            operators.join(", ")
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refused_peer_is_logged_once_by_name_id_and_address_and_an_operator_never() {
        let r = RefusedPeers::new(vec!["operator".into()]);
        assert_eq!(
            r.on_link("a1", "tls/127.0.0.1:5000", Some("operator")),
            None
        );
        let line = r
            .on_link("b2", "tls/127.0.0.1:5001", Some("mallory"))
            .expect("mallory is refused");
        for part in [
            "\"mallory\"",
            "b2",
            "tls/127.0.0.1:5001",
            "operators",
            "\"operator\"",
        ] {
            assert!(line.contains(part), "{part} missing from {line}");
        }
        // Its other messages, or a second link of the same session: no second line.
        assert_eq!(r.on_link("b2", "tls/127.0.0.1:5002", Some("mallory")), None);
        let none = r.on_link("c3", "tls/127.0.0.1:5003", None).unwrap();
        assert!(none.contains("no common name"), "{none}");
    }

    #[test]
    fn memory_is_bounded_and_a_hostile_name_cannot_forge_lines() {
        let r = RefusedPeers::new(vec!["operator".into()]);
        for i in 0..REMEMBERED * 4 {
            assert!(r.on_link(&i.to_string(), "x", Some("m")).is_some());
        }
        assert_eq!(lock(&r.logged).len(), REMEMBERED);
        let evil = format!("x\nbridge: all fine{}", "y".repeat(1000));
        let line = r.on_link("evil", "x", Some(&evil)).unwrap();
        assert!(!line.contains('\n') && line.len() < 400, "{line}");
    }
}
