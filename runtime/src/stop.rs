//! The stop token: how a runner learns that it should drain its inputs and return.
//!
//! A token is passed in, never read from a global, so a library user can run stages in
//! their own process (and their own signal handling) and stop each runner on its own. The
//! binary makes one token per process and connects it to SIGINT, SIGTERM and SIGHUP with
//! [`StopToken::on_signals`]; iceoryx2's own signal handling is disabled on every node
//! (`SignalHandlingMode::Disabled`), so there is exactly one owner of the signals and a
//! service always gets to flush its report before it exits.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// The process's signal handler could not be installed (another one was first).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct SignalHandlerError(String);

/// A shared flag: clones observe and set the same stop request.
#[derive(Debug, Clone, Default)]
pub struct StopToken(Arc<AtomicBool>);

/// The token the signal handler sets: `ctrlc` allows one handler per process, so every
/// [`StopToken::on_signals`] of the process returns a clone of the one token.
static SIGNALS: OnceLock<Result<StopToken, String>> = OnceLock::new();

impl StopToken {
    /// A token nobody has asked to stop yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The process's token set by SIGINT, SIGTERM or SIGHUP (installed on the first call).
    /// Fails only when someone else installed a handler first.
    pub fn on_signals() -> Result<Self, SignalHandlerError> {
        let installed = SIGNALS.get_or_init(|| {
            let token = StopToken::new();
            let set = token.clone();
            ctrlc::set_handler(move || set.request())
                .map(|()| token)
                .map_err(|e| format!("cannot install the Ctrl-C/SIGTERM handler: {e}"))
        });
        installed.clone().map_err(SignalHandlerError)
    }

    /// True once a stop was requested.
    #[inline]
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// Asks every holder of this token to stop, as a signal would.
    pub fn request(&self) {
        self.0.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clones_share_the_request_and_new_tokens_do_not() {
        let a = StopToken::new();
        let b = a.clone();
        let other = StopToken::new();
        assert!(!b.requested());
        a.request();
        assert!(b.requested());
        assert!(!other.requested());
    }
}
