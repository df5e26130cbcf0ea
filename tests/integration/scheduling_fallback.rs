//! The default wait mode `auto` where real-time scheduling is refused (no CAP_SYS_NICE, an
//! rtprio limit of 0, as for an ordinary user or in a container): every service falls back
//! to blocking on events, says why, and the pipeline still answers every pose.

use crate::common;

use std::os::unix::process::CommandExt;
use std::process::{Command, Stdio};

use common::*;

#[test]
fn auto_without_real_time_privilege_falls_back_to_events() {
    // Without setpriv CAP_SYS_NICE cannot be dropped.
    if peers::setpriv().is_none() {
        return;
    }
    let _pipeline = pipeline_lock();
    let prefix = unique_prefix("auto_fallback");
    let mut cmd = Command::new("setpriv");
    cmd.args(["--bounding-set=-sys_nice", "--inh-caps=-sys_nice", EXE])
        .args(["run", "--json", "--rate", "200", "--duration", "1.5"])
        .args(["--prefix", &prefix])
        .stdout(Stdio::piped());
    let no_rtprio = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: setrlimit is async-signal-safe and touches only the child being started.
    unsafe {
        cmd.pre_exec(move || {
            if libc::setrlimit(libc::RLIMIT_RTPRIO, &no_rtprio) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let out = cmd.output().expect("setpriv run");
    let j = json_of(&out);
    assert_eq!(j["wait"], "auto");
    let settled = j["scheduling"].as_object().expect("scheduling per service");
    assert_eq!(settled.len(), 4, "{settled:?}");
    for (role, how) in settled {
        let how = how.as_str().unwrap_or_default();
        let refused = format!(
            "event (auto: SCHED_FIFO {} refused: ",
            common::auto_priority(role)
        );
        assert!(how.starts_with(&refused), "{role} settled on {how:?}");
    }
    assert_eq!(j["poses_published"], 300);
    assert_eq!(j["commands_received"], 300, "{j}");
    assert_eq!(j["lost"], 0);
    assert_eq!(j["out_of_order"], 0);
}
