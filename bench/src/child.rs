//! Worker processes of the transport benchmark: this same binary, started with a hidden
//! first argument, speaking line by line on stdout (`listen ADDR`, `ready`, `report JSON`).
//! Every wait has a deadline, and a worker still running when its handle drops is killed
//! (by its own pid), so a failed run never hangs the benchmark or leaves processes behind.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

/// One started worker.
pub struct Worker {
    name: String,
    child: Child,
    lines: Receiver<String>,
}

impl Worker {
    /// Starts `exe` with `args`; its stdout is read by a thread, stderr passes through.
    pub fn start(name: &str, exe: &Path, args: &[String]) -> anyhow::Result<Self> {
        let mut child = Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", exe.display()))?;
        let out = child.stdout.take().context("no stdout pipe")?;
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Ok(Self {
            name: name.into(),
            child,
            lines,
        })
    }

    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The rest of the first line starting with `prefix ` (other lines are ignored),
    /// waiting at most `timeout`.
    pub fn expect(&mut self, prefix: &str, timeout: Duration) -> anyhow::Result<String> {
        let until = Instant::now() + timeout;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) => {
                    if let Some(rest) = line.strip_prefix(prefix) {
                        return Ok(rest.trim_start().to_string());
                    }
                }
                Err(RecvTimeoutError::Timeout) => {
                    bail!("{}: no '{prefix}' line within {timeout:?}", self.name)
                }
                Err(RecvTimeoutError::Disconnected) => {
                    let status = self.child.wait().ok();
                    bail!(
                        "{} exited ({}) before printing '{prefix}'",
                        self.name,
                        status.map_or("unknown status".into(), |s| s.to_string())
                    )
                }
            }
        }
    }

    /// Waits for the exit, at most `timeout`; a failure status is an error.
    pub fn wait(mut self, timeout: Duration) -> anyhow::Result<()> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(s) = self.child.try_wait()? {
                if !s.success() {
                    bail!("{} failed ({s})", self.name);
                }
                return Ok(());
            }
            if Instant::now() > until {
                bail!("{} did not exit within {timeout:?}", self.name);
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if matches!(self.child.try_wait(), Ok(None)) {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// A scratch directory removed when dropped.
pub struct Scratch(pub std::path::PathBuf);

impl Scratch {
    pub fn new(tag: &str) -> anyhow::Result<Self> {
        let dir = std::env::temp_dir().join(format!(
            "si-{tag}-{}-{}",
            std::process::id(),
            shared_intent::runtime::clock::monotonic_ns()
        ));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(Self(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Asks `child` (a service or robot process) to end with SIGTERM and waits up to `grace` for
/// it; a failed exit or an overrun is an error naming `what`, and an overrun kills it.
pub fn terminate(child: &mut Child, what: &str, grace: Duration) -> anyhow::Result<()> {
    // SAFETY: a signal to our own child's pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let deadline = Instant::now() + grace;
    loop {
        if let Some(status) = child.try_wait()? {
            if !status.success() {
                bail!("{what} failed ({status})");
            }
            return Ok(());
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            bail!("{what} did not end within {} s of SIGTERM", grace.as_secs());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_deadlines_and_failures() {
        let sh = Path::new("/bin/sh");
        let mut w = Worker::start(
            "echo",
            sh,
            &["-c".into(), "echo noise; echo listen /tmp/x; exit 0".into()],
        )
        .unwrap();
        assert_eq!(
            w.expect("listen", Duration::from_secs(5)).unwrap(),
            "/tmp/x"
        );
        assert!(w.expect("report", Duration::from_secs(5)).is_err());
        w.wait(Duration::from_secs(5)).unwrap();
        let mut slow = Worker::start("sleep", sh, &["-c".into(), "sleep 10".into()]).unwrap();
        let e = slow.expect("ready", Duration::from_millis(50)).unwrap_err();
        assert!(e.to_string().contains("within"), "{e}");
        drop(slow); // killed, not waited for 10 s
        let fail = Worker::start("fail", sh, &["-c".into(), "exit 3".into()]).unwrap();
        assert!(fail.wait(Duration::from_secs(5)).is_err());
    }
}
