//! The C header examples/c/shared_intent.h, which README.md offers to C and C++ peers, agrees
//! with the Rust `#[repr(C)]` types of ipc_types: examples/c/layout_check.c is compiled with
//! the system C compiler and run, and every size, alignment, field offset and constant it
//! prints must equal Rust's; the type name and topic the header gives each struct must be
//! the ones the pipeline registers. Needs a C compiler (`CC`, else `cc`): fails under CI
//! without one, skips loudly elsewhere (tests/common/peers.rs).

mod common;

use std::collections::BTreeMap;
use std::mem::{align_of, offset_of, size_of};
use std::path::Path;
use std::process::Command as Process;

use iceoryx2::prelude::ZeroCopySend;
use ipc_types::*;

/// What the header must say, computed from the Rust types.
fn rust_layout() -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    macro_rules! ty {
        ($c:literal, $t:ty, [$($f:ident),* $(,)?]) => {
            m.insert(format!("{} size", $c), size_of::<$t>() as u64);
            m.insert(format!("{} align", $c), align_of::<$t>() as u64);
            $(m.insert(format!("{}.{}", $c, stringify!($f)), offset_of!($t, $f) as u64);)*
        };
    }
    ty!(
        "shared_intent_hand_pose",
        HandPose,
        [seq, stamp_ns, position, orientation, buttons, flags]
    );
    ty!(
        "shared_intent_goal_set",
        GoalSet,
        [version, count, _pad, ids, positions]
    );
    ty!(
        "shared_intent_intent",
        Intent,
        [
            seq,
            stamp_ns,
            sent_ns,
            goal_set_version,
            count,
            best,
            confidence,
            probabilities,
            planned_velocity,
            method,
            flags
        ]
    );
    ty!(
        "shared_intent_command",
        Command,
        [
            seq,
            stamp_ns,
            sent_ns,
            velocity,
            user_velocity,
            planned_velocity,
            alpha,
            goal_id,
            flags
        ]
    );
    ty!(
        "shared_intent_robot_state",
        RobotState,
        [seq, stamp_ns, position, velocity]
    );
    for (name, v) in [
        ("SHARED_INTENT_MAX_GOALS", MAX_GOALS as u64),
        ("SHARED_INTENT_NO_GOAL", u64::from(NONE)),
        (
            "SHARED_INTENT_COMMAND_ASSISTED",
            u64::from(command_flags::ASSISTED),
        ),
        (
            "SHARED_INTENT_COMMAND_INTENT_STALE",
            u64::from(command_flags::INTENT_STALE),
        ),
        (
            "SHARED_INTENT_COMMAND_SAFE_STOP",
            u64::from(command_flags::SAFE_STOP),
        ),
    ] {
        m.insert(format!("const {name}"), v);
    }
    m
}

/// The lines layout_check prints, as `key value` pairs (`T size N align M` gives two).
fn parse(stdout: &str) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    for line in stdout.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        let num = |s: &str| -> u64 { s.parse().unwrap_or_else(|e| panic!("{line:?}: {e}")) };
        match f.as_slice() {
            [t, "size", s, "align", a] => {
                m.insert(format!("{t} size"), num(s));
                m.insert(format!("{t} align"), num(a));
            }
            ["const", name, v] => {
                m.insert(format!("const {name}"), num(v));
            }
            [field, off] => {
                m.insert(field.to_string(), num(off));
            }
            _ => panic!("unexpected line from layout_check: {line:?}"),
        }
    }
    m
}

#[test]
fn the_c_header_has_the_rust_layout() {
    let Some(cc) = common::peers::c_compiler() else {
        return;
    };
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/c");
    let dir = common::tmp();
    let exe = dir.path().join("layout_check");
    let out = Process::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I"])
        .arg(&src)
        .arg(src.join("layout_check.c"))
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {cc}: {e}"));
    assert!(
        out.status.success(),
        "{cc} failed on layout_check.c:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let run = Process::new(&exe).output().expect("run layout_check");
    assert!(
        run.status.success(),
        "layout_check exited with {}",
        run.status
    );
    let c = parse(&String::from_utf8_lossy(&run.stdout));
    let rust = rust_layout();
    let mut differences = Vec::new();
    for (k, v) in &rust {
        match c.get(k) {
            Some(cv) if cv == v => {}
            Some(cv) => differences.push(format!("{k}: C {cv}, Rust {v}")),
            None => differences.push(format!("{k}: not printed by layout_check.c")),
        }
    }
    for k in c.keys().filter(|k| !rust.contains_key(*k)) {
        differences.push(format!(
            "{k}: printed by layout_check.c, unknown to this test"
        ));
    }
    assert!(differences.is_empty(), "{}", differences.join("\n"));
}

/// The header's `/* topic "…", type name "…" */` line above each struct, and its default
/// prefix, are what the pipeline uses.
#[test]
fn the_c_header_names_the_registered_types_and_topics() {
    let header = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/c/shared_intent.h"),
    )
    .expect("header");
    // SAFETY: type_name only returns the string given in #[type_name].
    let expected = unsafe {
        [
            (
                Topic::HandPose,
                HandPose::type_name(),
                "shared_intent_hand_pose",
            ),
            (Topic::Goals, GoalSet::type_name(), "shared_intent_goal_set"),
            (Topic::Intent, Intent::type_name(), "shared_intent_intent"),
            (
                Topic::Command,
                Command::type_name(),
                "shared_intent_command",
            ),
            (
                Topic::RobotState,
                RobotState::type_name(),
                "shared_intent_robot_state",
            ),
        ]
    };
    for (topic, type_name, c_name) in expected {
        let comment = format!("topic \"{}\"", topic.suffix());
        let at = header
            .find(&comment)
            .unwrap_or_else(|| panic!("the header does not mention {comment}"));
        let rest = &header[at..];
        let line = rest.lines().next().unwrap_or_default();
        assert!(
            line.contains(&format!("type name \"{type_name}\"")),
            "{comment}: {line:?}, registered as {type_name}"
        );
        let typedef_end = rest.find('}').expect("struct body");
        assert!(
            rest[typedef_end..]
                .trim_start_matches(['}', ' '])
                .starts_with(c_name),
            "the struct after {comment} is not {c_name}"
        );
    }
    assert!(
        header.contains(&format!(
            "#define SHARED_INTENT_DEFAULT_PREFIX \"{DEFAULT_PREFIX}\""
        )),
        "default prefix differs from {DEFAULT_PREFIX}"
    );
}
