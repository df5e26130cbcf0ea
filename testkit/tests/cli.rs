//! The injector's command line: the list of cases, and clear errors for bad arguments or a
//! pipeline that is not there.

use std::process::Command;

/// Built by `cargo test --workspace` for this test, and so there for the pipeline's
/// hardening tests, which start it beside the `shared-intent` binary.
const EXE: &str = env!("CARGO_BIN_EXE_shared-intent-inject");

/// A prefix no other test uses.
fn unique_prefix(name: &str) -> String {
    format!("si_test_{name}_{}", std::process::id())
}

fn inject(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(EXE).args(args).output().expect("run inject");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn list_prints_one_line_per_case() {
    let (ok, stdout, _) = inject(&["--list"]);
    assert!(ok);
    let names: Vec<&str> = stdout
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    assert_eq!(names.len(), shared_intent_testkit::inject::CASES.len());
    for n in [
        "nan-position",
        "seq-restart",
        "goals-change",
        "still",
        "command-fast",
    ] {
        assert!(names.contains(&n), "{n} missing from {stdout}");
    }
}

#[test]
fn bad_arguments_are_named() {
    for (args, expect) in [
        (&["--case", "nope"][..], "unknown case \"nope\""),
        (&["--case", "still", "--rate", "0"][..], "--rate"),
        (&["--case", "still", "--duration=-1"][..], "--duration"),
        (&["--case", "still", "--every", "0"][..], "--every"),
        (&[][..], "--case"),
    ] {
        let (ok, _, stderr) = inject(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(stderr.contains(expect), "{args:?}: {stderr}");
    }
}

#[test]
fn no_pipeline_listening_is_an_error_not_a_hang() {
    let prefix = unique_prefix("inject_alone");
    let (ok, _, stderr) = inject(&["--prefix", &prefix, "--case", "still", "--wait", "0.3"]);
    assert!(!ok);
    assert!(stderr.contains("no pipeline is listening"), "{stderr}");
    assert!(stderr.contains("hand_pose readers 0/2"), "{stderr}");
}
