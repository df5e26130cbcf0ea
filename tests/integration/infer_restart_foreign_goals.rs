//! A foreign writer — the official iceoryx2 Python binding, as README's client — publishes
//! its goal set once and never refreshes late joiners; infer is killed with SIGKILL and
//! restarted mid-stream. The restarted infer must get the goal set anyway (blend keeps it and
//! republishes it for an infer whose intents say it has none), and commands must be
//! unflagged (not intent-stale) again within 1 s of the restart. Prints the time from the
//! restart to the first fresh intent.

use crate::common;

use std::process::{Command, Stdio};
use std::time::Duration;

use common::tap::CommandTap;
use common::*;
use ipc_types::command_flags;
use shared_intent::runtime::clock::monotonic_ns;

const RATE_HZ: u32 = 200;
const POSES: u32 = 1400; // 7 s

#[test]
fn a_restarted_infer_recovers_the_goal_set_of_a_writer_that_sent_it_once() {
    let Some(python) = peers::python_with_iceoryx2() else {
        return;
    };
    let root = env!("CARGO_MANIFEST_DIR");
    let prefix = unique_prefix("restart_goals");
    let rate = RATE_HZ.to_string();
    let args = [
        "--prefix",
        prefix.as_str(),
        "--rate",
        rate.as_str(),
        "--quiet",
    ];
    let actuate = Proc::start("actuate", &args);
    let blend = Proc::start("blend", &args);
    let infer = Proc::start("infer", &args);
    let tap = CommandTap::start(&prefix);
    // The services are up and subscribed within ~50 ms here: 500 ms (10×) before the writer.
    std::thread::sleep(Duration::from_millis(500));
    let count = POSES.to_string();
    let writer = Command::new(python)
        .arg(format!("{root}/examples/python/client.py"))
        .args([
            "--prefix", &prefix, "--count", &count, "--rate", &rate, "--quiet",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("python writer");

    let writer_started_ns = monotonic_ns();
    std::thread::sleep(Duration::from_secs(2));
    let kill_ns = monotonic_ns();
    infer.kill();
    let restart_ns = monotonic_ns();
    let infer = Proc::start("infer", &args);

    let out = writer.wait_with_output().expect("python writer");
    assert!(
        out.status.success(),
        "writer failed: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // Lets the last commands through: pose to command takes well under 1 ms here, 300 ms is
    // 60 periods at 200 Hz.
    std::thread::sleep(Duration::from_millis(300));
    let seen = tap.all();
    for p in [infer, blend, actuate] {
        assert!(p.stop().success());
    }

    // Commands for poses captured after the restart.
    let after: Vec<_> = seen
        .iter()
        .filter(|(_, c)| c.stamp_ns > restart_ns)
        .map(|(_, c)| *c)
        .collect();
    assert!(
        after.len() > 500,
        "only {} commands after the restart",
        after.len()
    );
    let fresh = |c: &ipc_types::Command| c.flags & command_flags::INTENT_STALE == 0;
    let first_fresh = after
        .iter()
        .find(|c| fresh(c))
        .map(|c| (c.stamp_ns - restart_ns) as f64 * 1e-6)
        .expect("no fresh intent at all after the restart");
    let within = |lo: u64, hi: u64| {
        let w: Vec<_> = after
            .iter()
            .filter(|c| c.stamp_ns >= restart_ns + lo && c.stamp_ns < restart_ns.saturating_add(hi))
            .collect();
        (w.iter().filter(|c| !fresh(c)).count(), w.len())
    };
    let (stale_first, n_first) = within(0, 1_000_000_000);
    let (stale_later, n_later) = within(1_000_000_000, u64::MAX);
    let last_stale = after
        .iter()
        .filter(|c| !fresh(c))
        .map(|c| (c.stamp_ns - restart_ns) as f64 * 1e-6)
        .fold(0.0, f64::max);
    let assisted_later = after
        .iter()
        .filter(|c| c.stamp_ns >= restart_ns + 1_000_000_000)
        .filter(|c| c.flags & command_flags::ASSISTED != 0)
        .count();
    println!(
        "infer restart with a once-only foreign goal writer: first fresh intent {first_fresh:.1} ms after the restart, last stale {last_stale:.1} ms; \
         stale in the first second {stale_first}/{n_first}, after it {stale_later}/{n_later}; assisted after 1 s {assisted_later}"
    );
    // The baseline: how often an intent misses its age on this machine anyway (load, steal),
    // measured in the same run before the kill.
    let before: Vec<_> = seen
        .iter()
        .map(|(_, c)| c)
        .filter(|c| c.stamp_ns > writer_started_ns + 500_000_000 && c.stamp_ns < kill_ns)
        .collect();
    let stale_before = before.iter().filter(|c| !fresh(c)).count();
    let rate = |a: usize, n: usize| a as f64 / n.max(1) as f64;
    println!(
        "baseline before the kill: stale {stale_before}/{} ({:.1} %); more than 1 s after the restart: {:.1} %",
        before.len(),
        100.0 * rate(stale_before, before.len()),
        100.0 * rate(stale_later, n_later)
    );
    // The writer runs 7 s and infer restarts after 2 s: ~4 s (800 commands at 200 Hz) lie
    // more than 1 s after the restart; 400 is a 2× margin.
    assert!(
        n_later > 400,
        "only {n_later} commands more than 1 s after the restart"
    );
    // A goal set that never reached the restarted infer flags every command (100 %). Late
    // intents on a loaded host flag some anyway, in bursts: with four builds beside the test
    // on 2 cores, 7-12 % of the commands more than 1 s after the restart were flagged while
    // the 1.5 s baseline before the kill happened to see none. The margin, 25 points over
    // the baseline, keeps the test far from both.
    assert!(
        rate(stale_later, n_later) <= rate(stale_before, before.len()) + 0.25,
        "commands still intent-stale more than 1 s after the restart: {stale_later}/{n_later} against {stale_before}/{} before",
        before.len()
    );
    // The claim under test (1 s); measured here: tens of ms (the test prints it).
    assert!(
        first_fresh < 1000.0,
        "first fresh intent {first_fresh} ms after the restart"
    );
    assert!(
        assisted_later > 0,
        "no assisted command after the restart: goals never reached infer?"
    );
}
