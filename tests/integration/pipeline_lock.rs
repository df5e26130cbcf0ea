//! The pipeline lock of tests/integration/common (which keeps real-time pipelines of different tests from
//! overlapping) excludes other threads of the same test binary and other processes, and is
//! re-entrant on the thread that holds it.

use crate::common;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use common::*;
use shared_intent_testkit::pipeline_lock::pipeline_lock_path;

#[test]
fn the_lock_excludes_other_threads_and_processes_and_is_reentrant() {
    let held = pipeline_lock();
    // Re-entrant: a test holding it can start services, which take it too.
    let again = pipeline_lock();
    assert!(Arc::ptr_eq(&held, &again));
    drop(again);

    // Another process cannot take it (flock(1) from util-linux, what setpriv comes with).
    let path = pipeline_lock_path();
    let other = std::process::Command::new("flock")
        .args(["--nonblock", "--exclusive"])
        .arg(&path)
        .arg("true")
        .status();
    if let Ok(status) = other {
        assert!(!status.success(), "another process took the held lock");
    }

    // Another thread waits until it is released.
    let got = Arc::new(AtomicBool::new(false));
    let g = got.clone();
    let waiter = std::thread::spawn(move || {
        let _lock = pipeline_lock();
        g.store(true, Ordering::SeqCst);
    });
    std::thread::sleep(Duration::from_millis(300));
    assert!(
        !got.load(Ordering::SeqCst),
        "another thread took the held lock"
    );
    drop(held);
    waiter.join().expect("waiter");
    assert!(got.load(Ordering::SeqCst));

    // Released: another process gets it. Not with --nonblock: the lock is machine-wide, and a
    // test of another binary or checkout (or a benchmark) may take it in the meantime and
    // hold it for the length of its pipeline, which is seconds to minutes; 600 s is far more.
    if let Ok(status) = std::process::Command::new("flock")
        .args(["--timeout", "600", "--exclusive"])
        .arg(&path)
        .arg("true")
        .status()
    {
        assert!(status.success(), "the released lock is still held");
    }
}
