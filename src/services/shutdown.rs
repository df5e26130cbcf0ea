//! Who owns the signals: this process, through `ctrlc` (SIGINT, SIGTERM, SIGHUP with the
//! `termination` feature). iceoryx2's own handling is disabled on every node and wait set
//! (`SignalHandlingMode::Disabled`), so there is exactly one owner and a service always gets
//! to flush its report before it exits.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

static STOP: AtomicBool = AtomicBool::new(false);
static INSTALL: Once = Once::new();

/// Installs the handler once per process; later calls are no-ops. Fails only when another
/// handler was installed by someone else.
pub fn install() -> anyhow::Result<()> {
    let mut result = Ok(());
    INSTALL.call_once(|| {
        result = ctrlc::set_handler(|| STOP.store(true, Ordering::SeqCst))
            .map_err(|e| anyhow::anyhow!("cannot install the Ctrl-C/SIGTERM handler: {e}"));
    });
    result
}

/// True once a termination signal arrived (or [`request`] was called).
#[inline]
pub fn requested() -> bool {
    STOP.load(Ordering::Relaxed)
}

/// Asks the loops of this process to stop, as a signal would.
pub fn request() {
    STOP.store(true, Ordering::SeqCst);
}
