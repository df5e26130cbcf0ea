//! The one supervisor of the multi-process runs — `run`, `run --side`, `run --ros2` and
//! `study --pipeline` (through `run`'s parts) — so each starts, stops and reads its services
//! the same way:
//! - one scratch directory per run, holding the config every child reads and the report each
//!   writes, removed when the run ends however it ends;
//! - the services started in the order given (readers first, so no message is sent before
//!   its reader exists); when one cannot start, those already running are stopped;
//! - stopped in pipeline order ([`PIPELINE_ORDER`]), each with SIGTERM and a grace period to
//!   drain what the previous one sent, SIGKILL after it; a service that fails is an error
//!   naming it;
//! - their reports read back by role, an absent one an error naming the role.
//!
//! What each run does between start and stop (wait for the publisher, for a duration, or run
//! the ROS 2 bridge in this process) stays with it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command as Process, ExitStatus};
use std::time::{Duration, Instant};

use anyhow::{bail, Context};

use super::config::PipelineConfig;
use crate::runtime::clock::monotonic_ns;
use crate::runtime::report::ServiceReport;

/// How long a child may take to drain and exit after SIGTERM.
const STOP_GRACE: Duration = Duration::from_secs(10);

/// The order services stop in: each drains what the one before it sent.
pub const PIPELINE_ORDER: [&str; 5] = ["publish", "bridge", "infer", "blend", "actuate"];

/// The services of one run: its scratch directory and its children.
pub struct Services {
    // (Declared before `scratch` so the children are stopped before their files go.)
    children: Children,
    scratch: Scratch,
    config: PathBuf,
}

impl Services {
    /// Writes `cfg` into a new scratch directory (named after `tag`) and starts `roles` of
    /// the binary `exe`, in that order.
    pub fn start(
        exe: &Path,
        cfg: &PipelineConfig,
        roles: &[&'static str],
        tag: &str,
    ) -> anyhow::Result<Self> {
        let dir = std::env::temp_dir().join(format!(
            "shared-intent-{tag}-{}-{}",
            std::process::id(),
            monotonic_ns()
        ));
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let scratch = Scratch(dir);
        let config = scratch.0.join("config.toml");
        std::fs::write(&config, cfg.to_toml())
            .with_context(|| format!("writing {}", config.display()))?;
        let mut services = Self {
            children: Children { procs: Vec::new() },
            scratch,
            config,
        };
        for &role in roles {
            let report = services.report_path(role);
            match spawn(exe, role, &services.config, &report) {
                Ok(c) => services.children.procs.push((role, c)),
                Err(e) => {
                    services.kill_all();
                    return Err(e);
                }
            }
        }
        Ok(services)
    }

    /// Where `role` writes its report.
    pub fn report_path(&self, role: &str) -> PathBuf {
        self.scratch.0.join(format!("{role}.json"))
    }

    /// `role`'s report, once it has stopped.
    pub fn report(&self, role: &str) -> anyhow::Result<ServiceReport> {
        ServiceReport::read(&self.report_path(role))
            .with_context(|| format!("the {role} service left no report"))
    }

    /// The running children, for a run's own waiting (exit statuses, signals, memory).
    pub(crate) fn children(&mut self) -> &mut Children {
        &mut self.children
    }

    /// Stops every service except `publish` (which a run waits for, or signals, itself) in
    /// [`PIPELINE_ORDER`]; a service that fails to stop cleanly is an error naming it.
    pub fn stop_in_order(&mut self) -> anyhow::Result<()> {
        for role in PIPELINE_ORDER.into_iter().filter(|&r| r != "publish") {
            if !self.children.has(role) {
                continue;
            }
            let status = self.children.stop(role)?;
            if !status.success() {
                bail!("the {role} service failed ({status})");
            }
        }
        Ok(())
    }

    /// Stops every service after a failure ([`Children::kill_all`]).
    pub fn kill_all(&mut self) {
        self.children.kill_all();
    }
}

/// A run that ends early (an error, a panic) leaves no service behind: those still running
/// are stopped as after a failure; those already stopped are not signalled again.
impl Drop for Services {
    fn drop(&mut self) {
        self.children.kill_all();
    }
}

/// Child processes by role.
pub(crate) struct Children {
    pub(crate) procs: Vec<(&'static str, Child)>,
}

impl Children {
    fn has(&self, role: &str) -> bool {
        self.procs.iter().any(|(r, _)| *r == role)
    }

    pub(crate) fn signal(&self, role: &str, sig: libc::c_int) {
        if let Some((_, c)) = self.procs.iter().find(|(r, _)| *r == role) {
            // SAFETY: kill with a pid of our own child; failure (already exited) is harmless.
            unsafe { libc::kill(c.id() as libc::pid_t, sig) };
        }
    }

    pub(crate) fn pids(&self) -> impl Iterator<Item = (&'static str, u32)> + '_ {
        self.procs.iter().map(|(r, c)| (*r, c.id()))
    }

    pub(crate) fn try_wait(&mut self, role: &str) -> anyhow::Result<Option<ExitStatus>> {
        match self.procs.iter_mut().find(|(r, _)| *r == role) {
            Some((_, c)) => c.try_wait().with_context(|| format!("waiting for {role}")),
            None => Ok(None),
        }
    }

    /// SIGTERM, then wait for a drained exit; SIGKILL after the grace period.
    pub(crate) fn stop(&mut self, role: &str) -> anyhow::Result<ExitStatus> {
        self.signal(role, libc::SIGTERM);
        let until = Instant::now() + STOP_GRACE;
        loop {
            if let Some(s) = self.try_wait(role)? {
                return Ok(s);
            }
            if Instant::now() > until {
                self.signal(role, libc::SIGKILL);
                bail!("{role} did not stop within {STOP_GRACE:?} and was killed");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Stops every child after a failure: SIGTERM first so none is killed half-way through
    /// creating a service (which would leave it unopenable), SIGKILL for those still running
    /// after the grace period.
    /// A child already waited for is left alone: its pid may belong to another process now.
    pub(crate) fn kill_all(&mut self) {
        for (_, c) in &mut self.procs {
            if matches!(c.try_wait(), Ok(None)) {
                // SAFETY: kill with the pid of our own child, not yet waited for.
                unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
            }
        }
        let until = Instant::now() + STOP_GRACE;
        for (_, c) in &mut self.procs {
            while matches!(c.try_wait(), Ok(None)) && Instant::now() < until {
                std::thread::sleep(Duration::from_millis(5));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// A scratch directory for the run's config and reports, removed when dropped.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn spawn(exe: &Path, role: &'static str, config: &Path, report: &Path) -> anyhow::Result<Child> {
    use std::os::unix::process::CommandExt;
    Process::new(exe)
        .arg(role)
        .arg("--config")
        .arg(config)
        .arg("--report")
        .arg(report)
        .arg("--quiet")
        // Own process group: a Ctrl-C reaches only `run`, which stops the children in order.
        .process_group(0)
        .spawn()
        .with_context(|| format!("cannot start {} {role}", exe.display()))
}
