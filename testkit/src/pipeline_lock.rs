//! The machine-wide pipeline lock: an exclusive `flock` on one file in the system temp dir.
//!
//! Every service of a pipeline runs at real-time priority where the system grants it, so two
//! pipelines at once on a 2-core machine starve each other and every latency bound or figure
//! measured then is wrong. Tests that start pipelines and the benchmark report that times them
//! take this lock, so neither overlaps another test's or benchmark's pipeline, across checkouts.

use std::os::fd::AsRawFd;
use std::path::PathBuf;

/// The lock file every test binary and benchmark of every checkout on the machine shares.
pub fn pipeline_lock_path() -> PathBuf {
    std::env::temp_dir().join("shared-intent-test-pipelines.lock")
}

/// A held lock; released when dropped (the descriptor closes).
#[derive(Debug)]
pub struct PipelineLock {
    _file: std::fs::File,
}

impl PipelineLock {
    /// Waits until no other holder has the lock, then takes it. Each call opens the file
    /// itself, so the lock also excludes other threads of this process.
    pub fn acquire() -> std::io::Result<Self> {
        let path = pipeline_lock_path();
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .or_else(|_| std::fs::File::open(&path))
            .map_err(|e| with_path(e, "cannot open the pipeline lock"))?;
        // Anyone may take the lock, whoever created the file; a file of another owner keeps
        // its mode, which is fine as long as it can be opened.
        let _ =
            std::fs::set_permissions(&path, std::os::unix::fs::PermissionsExt::from_mode(0o666));
        loop {
            // SAFETY: flock on a descriptor we own.
            if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX) } == 0 {
                return Ok(Self { _file: file });
            }
            let e = std::io::Error::last_os_error();
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(with_path(e, "flock"));
            }
        }
    }
}

fn with_path(e: std::io::Error, what: &str) -> std::io::Error {
    std::io::Error::new(
        e.kind(),
        format!("{what} {}: {e}", pipeline_lock_path().display()),
    )
}
