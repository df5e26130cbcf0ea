//! CPU time of processes and threads: getrusage for a process's own time, thread CPU time
//! for per-step kernel timings (immune to preemption on a shared machine), and a wrapper
//! that measures each iceoryx2 service process of `run_with` individually.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicI32, Ordering};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

/// User and system CPU seconds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CpuTime {
    pub user: f64,
    pub system: f64,
}

impl CpuTime {
    pub fn total(&self) -> f64 {
        self.user + self.system
    }

    fn of(u: &libc::rusage) -> Self {
        let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
        Self {
            user: tv(u.ru_utime),
            system: tv(u.ru_stime),
        }
    }

    /// This process so far.
    pub fn of_self() -> Self {
        // SAFETY: getrusage fills the struct we own.
        let mut u: libc::rusage = unsafe { std::mem::zeroed() };
        unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
        Self::of(&u)
    }
}

/// CPU time of the calling thread, s.
#[inline]
pub fn thread_cpu_seconds() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own; the clock id is a constant.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The 1-minute load average (from /proc/loadavg), for the record of a run.
pub fn load_average() -> Option<[f64; 3]> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    let mut it = s.split_whitespace().map(|x| x.parse::<f64>().ok());
    Some([it.next()??, it.next()??, it.next()??])
}

/// Environment variables through which [`wrap_main`] learns what to run and where to write.
pub const WRAP_EXE: &str = "SI_BENCH_WRAP_EXE";
pub const WRAP_DIR: &str = "SI_BENCH_WRAP_DIR";

static CHILD: AtomicI32 = AtomicI32::new(0);

extern "C" fn forward(sig: libc::c_int) {
    let pid = CHILD.load(Ordering::SeqCst);
    if pid > 0 {
        // SAFETY: kill is async-signal-safe; the pid is our own child.
        unsafe { libc::kill(pid, sig) };
    }
}

/// If this process was started as a service wrapper (`WRAP_EXE` set and the first argument
/// a pipeline role), runs the real service under it, forwarding SIGTERM/SIGINT, writes the
/// service's CPU time to `WRAP_DIR/<role>.cpu.json` and returns its exit code. `None`: not a
/// wrapper, carry on as usual. Every bench binary that passes itself to `run_with` calls this
/// first thing in `main`.
pub fn wrap_main() -> Option<i32> {
    let exe = std::env::var_os(WRAP_EXE)?;
    let args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let role = args.first()?.to_str()?.to_string();
    if !["publish", "infer", "blend", "actuate"].contains(&role.as_str()) {
        return None;
    }
    Some(match wrap(Path::new(&exe), &role, &args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("service wrapper for {role}: {e:#}");
            1
        }
    })
}

fn wrap(exe: &Path, role: &str, args: &[std::ffi::OsString]) -> anyhow::Result<i32> {
    let dir = std::env::var_os(WRAP_DIR).context("SI_BENCH_WRAP_DIR not set")?;
    // SAFETY: installing a handler that only calls the async-signal-safe kill.
    unsafe {
        libc::signal(libc::SIGTERM, forward as *const () as libc::sighandler_t);
        libc::signal(libc::SIGINT, forward as *const () as libc::sighandler_t);
    }
    let child = std::process::Command::new(exe)
        .args(args)
        .env_remove(WRAP_EXE)
        .spawn()
        .with_context(|| format!("cannot start {}", exe.display()))?;
    let pid = child.id() as libc::pid_t;
    CHILD.store(pid, Ordering::SeqCst);
    let mut status = 0;
    // SAFETY: wait4 on our own child, writing into locals we own.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
        if r == pid {
            break;
        }
        let err = std::io::Error::last_os_error();
        if err.kind() != std::io::ErrorKind::Interrupted {
            bail!("waiting for {role}: {err}");
        }
    }
    let cpu = CpuTime::of(&usage);
    let path = PathBuf::from(dir).join(format!("{role}.cpu.json"));
    std::fs::write(&path, serde_json::to_string(&cpu)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(if libc::WIFEXITED(status) {
        libc::WEXITSTATUS(status)
    } else {
        128 + libc::WTERMSIG(status)
    })
}

/// Reads the per-role CPU times the wrappers wrote into `dir`.
pub fn read_wrapped(dir: &Path) -> anyhow::Result<std::collections::BTreeMap<String, CpuTime>> {
    let mut out = std::collections::BTreeMap::new();
    for role in ["publish", "infer", "blend", "actuate"] {
        let path = dir.join(format!("{role}.cpu.json"));
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("the {role} wrapper left no {}", path.display()))?;
        let cpu: CpuTime =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        out.insert(role.to_string(), cpu);
    }
    Ok(out)
}

/// The machine's CPU time stolen by the hypervisor so far (the `steal` column of
/// `/proc/stat`, all CPUs), and the total of all columns, in clock ticks: the difference of
/// two readings over a run says how much of the run the host took away.
pub fn steal_ticks() -> Option<(u64, u64)> {
    let text = std::fs::read_to_string("/proc/stat").ok()?;
    let line = text.lines().find(|l| l.starts_with("cpu "))?;
    let v: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .filter_map(|x| x.parse().ok())
        .collect();
    Some((*v.get(7)?, v.iter().sum()))
}

/// The share of CPU time stolen between two [`steal_ticks`] readings, %.
pub fn steal_percent(before: Option<(u64, u64)>, after: Option<(u64, u64)>) -> Option<f64> {
    let ((s0, t0), (s1, t1)) = (before?, after?);
    (t1 > t0).then(|| 100.0 * (s1 - s0) as f64 / (t1 - t0) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn own_cpu_time_grows_with_work() {
        let a = CpuTime::of_self();
        let t = thread_cpu_seconds();
        let mut x = 0u64;
        while thread_cpu_seconds() - t < 0.02 {
            x = x.wrapping_add(std::hint::black_box(1));
        }
        std::hint::black_box(x);
        let b = CpuTime::of_self();
        assert!(b.total() >= a.total() + 0.01, "{a:?} -> {b:?}");
        assert!(load_average().is_some());
    }
}
