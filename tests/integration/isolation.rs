//! Isolation: the pipeline's shared memory and sockets belong to the user who runs it (iceoryx2
//! creates them owner-only unless built with its `dev_permissions` feature, which this project
//! never enables), another user can neither read them nor join; and two pipelines with
//! different prefixes never see each other's messages. The one exception is iceoryx2's
//! machine-wide node counter, world-writable by design and holding no message data.

use crate::common;

use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use common::*;
use ipc_types::{Intent, Topic};
use shared_intent::runtime::iceoryx::ports::Ports;
use shared_intent::services::PipelineConfig;

const NOBODY: u32 = 65534;

/// Every iceoryx2 file and directory on this machine: shared memory in /dev/shm, sockets,
/// static configs and node state under /tmp/iceoryx2. A directory that cannot be listed
/// fails the test (an unlistable directory would make every check below vacuous); one that
/// vanished meanwhile (another test's node, removed) is passed over.
fn iceoryx2_resources() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let entries = match std::fs::read_dir(dir) {
            Ok(entries) => entries,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return,
            Err(e) => panic!("cannot list {}: {e}", dir.display()),
        };
        for e in entries {
            let path = e
                .unwrap_or_else(|e| panic!("listing {}: {e}", dir.display()))
                .path();
            out.push(path.clone());
            if path.is_dir() {
                walk(&path, out);
            }
        }
    }
    let mut out: Vec<PathBuf> = std::fs::read_dir("/dev/shm")
        .unwrap_or_else(|e| panic!("cannot list /dev/shm: {e}"))
        .map(|e| e.unwrap_or_else(|e| panic!("listing /dev/shm: {e}")).path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("iox2_"))
        })
        .collect();
    let root = Path::new("/tmp/iceoryx2");
    assert!(root.is_dir(), "no {} while a pipeline runs", root.display());
    walk(root, &mut out);
    out
}

/// `run` in the background for `seconds` under `prefix`.
fn start_run(prefix: &str, seconds: &str, goals: &str, rate: &str) -> std::process::Child {
    Process::new(EXE)
        .args([
            "run",
            "--prefix",
            prefix,
            "--duration",
            seconds,
            "--goals",
            goals,
        ])
        .args(["--rate", rate, "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start run")
}

fn finish_run(child: std::process::Child) -> serde_json::Value {
    let out = child.wait_with_output().expect("run output");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "run failed: {stderr}");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {stderr}"))
}

#[test]
fn shared_memory_is_owner_only_and_another_user_cannot_join() {
    let _pipeline = pipeline_lock();
    let prefix = unique_prefix("owner_only");
    let run = start_run(&prefix, "3", "2", "200");
    // `run` has its services up and its shared memory created within ~0.3 s here: 1.5 s is
    // 5× that, and the run lasts 3 s, so the look falls inside it either way.
    std::thread::sleep(Duration::from_millis(1500));

    let resources = iceoryx2_resources();
    assert!(
        resources.iter().any(|p| p.starts_with("/dev/shm")),
        "no iceoryx2 shared memory while a pipeline runs"
    );
    assert!(
        resources.iter().any(|p| p.starts_with("/tmp/iceoryx2/")),
        "nothing under /tmp/iceoryx2 while a pipeline runs"
    );
    for path in &resources {
        let Ok(meta) = std::fs::symlink_metadata(path) else {
            continue; // removed by another test meanwhile
        };
        let mode = meta.permissions().mode() & 0o777;
        if path.to_string_lossy().ends_with(".global_mgmt") {
            // iceoryx2's machine-wide node counter (4 bytes, no data), shared by every user
            // on purpose (`enable_global_access` in its global_management_segment.rs).
            continue;
        }
        if meta.is_dir() {
            // iceoryx2 lets the group list its directories; nobody else may enter, nobody but
            // the owner may change them.
            assert_eq!(mode & 0o027, 0, "{} has mode {mode:o}", path.display());
        } else {
            assert_eq!(mode & 0o077, 0, "{} has mode {mode:o}", path.display());
        }
    }

    // The other-user checks need root to run a process as nobody.
    if peers::root().is_some() {
        let shm: Vec<&PathBuf> = resources
            .iter()
            .filter(|p| p.starts_with("/dev/shm"))
            .collect();
        for path in shm.iter().take(20) {
            let read = Process::new("cat")
                .arg(path)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .uid(NOBODY)
                .gid(NOBODY)
                .status()
                .expect("cat as nobody");
            assert!(!read.success(), "nobody could read {}", path.display());
        }
        // A copy nobody may execute: the checkout itself may sit in a directory only its
        // owner can enter (a `mktemp -d` clone), which would refuse the exec, not the join.
        let exe_dir = tempfile::tempdir().expect("temp dir");
        let exe = exe_dir.path().join("shared-intent");
        std::fs::copy(EXE, &exe).expect("copy the binary");
        for p in [exe_dir.path(), exe.as_path()] {
            std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755)).expect("chmod");
        }
        let join = Process::new(&exe)
            .args(["monitor", "--prefix", &prefix, "--once"])
            .uid(NOBODY)
            .gid(NOBODY)
            .stdin(Stdio::null())
            .output()
            .expect("monitor as nobody");
        assert!(
            !join.status.success(),
            "another user joined the pipeline: {}",
            String::from_utf8_lossy(&join.stdout)
        );
        let stderr = String::from_utf8_lossy(&join.stderr);
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let report = finish_run(run);
    assert!(report["commands_received"].as_u64().unwrap_or(0) > 0);
}

/// Collects the goal counts of the intents on `prefix` for `wait`.
fn intent_counts(prefix: &str, wait: Duration) -> std::thread::JoinHandle<Vec<u32>> {
    let prefix = prefix.to_string();
    let (ready_tx, ready_rx) = mpsc::channel();
    let handle = std::thread::spawn(move || {
        let ports = Ports::new(&prefix, "test_tap", PipelineConfig::default().queue_depth)
            .expect("tap node");
        let sub = ports
            .subscriber::<Intent>(Topic::Intent, false)
            .expect("tap subscriber");
        let _ = ready_tx.send(());
        let until = std::time::Instant::now() + wait;
        let mut counts = Vec::new();
        while std::time::Instant::now() < until {
            while let Some(i) = sub.receive().expect("tap receive") {
                counts.push(i.count);
            }
            std::thread::sleep(Duration::from_millis(1));
        }
        counts
    });
    ready_rx
        .recv_timeout(Duration::from_secs(10))
        .expect("tap ready");
    handle
}

#[test]
fn pipelines_with_different_prefixes_never_see_each_other() {
    // Two pipelines at once, on purpose: the lock keeps out everyone else's.
    let _pipeline = pipeline_lock();
    let (a, b) = (unique_prefix("iso_a"), unique_prefix("iso_b"));
    let taps = [
        intent_counts(&a, Duration::from_secs(4)),
        intent_counts(&b, Duration::from_secs(4)),
    ];
    let runs = [
        start_run(&a, "2", "2", "400"),
        start_run(&b, "2", "5", "300"),
    ];
    let reports: Vec<serde_json::Value> = runs.into_iter().map(finish_run).collect();
    for (r, (goals, poses)) in reports.iter().zip([(2, 800), (5, 600)]) {
        assert_eq!(r["goals"], goals, "{r}");
        assert_eq!(r["poses_published"], poses, "{r}");
        assert_eq!(r["commands_received"], poses, "{r}");
        assert_eq!(r["out_of_order"], 0, "{r}");
        assert_eq!(r["invalid_messages"], 0, "{r}");
    }
    for (tap, goals) in taps.into_iter().zip([2u32, 5]) {
        let counts = tap.join().expect("tap thread");
        assert!(
            !counts.is_empty(),
            "no intents seen on the {goals}-goal pipeline"
        );
        assert!(
            counts.iter().all(|&c| c == goals || c == 0),
            "an intent of the other pipeline leaked: counts {:?}",
            counts
                .iter()
                .filter(|&&c| c != goals)
                .take(5)
                .collect::<Vec<_>>()
        );
    }
}
