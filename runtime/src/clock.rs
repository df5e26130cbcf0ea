//! CLOCK_MONOTONIC, the one clock of the pipeline: every `stamp_ns`/`sent_ns` comes from it,
//! so stamps taken in different processes on one machine are comparable.

/// Nanoseconds of CLOCK_MONOTONIC.
#[inline]
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CLOCK_REALTIME now, ns since the epoch.
pub fn realtime_ns() -> i64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    ts.tv_sec * 1_000_000_000 + ts.tv_nsec
}

/// `realtime − monotonic` now, ns: both clocks read back to back, the monotonic one twice
/// and averaged, so the offset is good to the read time (~50 ns). What turns a pipeline
/// stamp into a time since the epoch (ROS time, a Foxglove timestamp).
pub fn offset_ns() -> i64 {
    let a = monotonic_ns() as i64;
    let r = realtime_ns();
    let b = monotonic_ns() as i64;
    r - (a + (b - a) / 2)
}

/// Sleeps until the monotonic clock reads `deadline_ns` (absolute, so periodic loops do not
/// drift). Returns early only on a signal, which callers treat like a spurious wake-up.
pub fn sleep_until_ns(deadline_ns: u64) {
    let ts = libc::timespec {
        tv_sec: (deadline_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (deadline_ns % 1_000_000_000) as libc::c_long,
    };
    // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
    unsafe {
        libc::clock_nanosleep(
            libc::CLOCK_MONOTONIC,
            libc::TIMER_ABSTIME,
            &ts,
            std::ptr::null_mut(),
        )
    };
}

/// Asks the kernel for timer wake-ups precise to ~1 µs instead of the default 50 µs slack;
/// the hybrid wait strategy and the publisher's period depend on it. Best effort.
pub fn tighten_timer_slack() {
    // SAFETY: PR_SET_TIMERSLACK takes one unsigned long argument; failure is harmless.
    unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
}

/// Switches the calling thread (a service's main thread) to SCHED_FIFO at `priority`
/// (1-99). Returns an error naming the reason (typically missing CAP_SYS_NICE or a zero
/// real-time budget in the cgroup).
pub fn set_realtime_priority(priority: u8) -> std::io::Result<()> {
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    // SAFETY: sched_setscheduler on our own process (pid 0) with a valid param.
    if unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_sleep_until() {
        let a = monotonic_ns();
        sleep_until_ns(a + 2_000_000);
        let b = monotonic_ns();
        assert!(b >= a + 2_000_000, "slept {} ns", b - a);
    }
}
