//! The C header examples/c/shared_intent.h, which README.md offers to C and C++ peers, agrees
//! with the Rust `#[repr(C)]` types of ipc_types: examples/c/layout_check.c is compiled with
//! the system C compiler and run, and every size, alignment, field offset and constant it
//! prints must equal Rust's; the type name and topic the header gives each struct must be
//! the ones the pipeline registers. The same for the Python ctypes mirror. Needs a C
//! compiler (`CC`, else `cc`) and a Python: fails under CI without them, skips loudly
//! elsewhere (tests/integration/common/peers.rs).

use crate::common;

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
            flags,
            model_version,
            model_approaches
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
    ty!(
        "shared_intent_joint_state",
        JointState,
        [seq, stamp_ns, count, flags, position, velocity]
    );
    ty!(
        "shared_intent_obstacle_set",
        ObstacleSet,
        [version, count, _pad, centers, radii]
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
        ("SHARED_INTENT_MAX_JOINTS", MAX_JOINTS as u64),
        (
            "SHARED_INTENT_JOINT_STOPPING",
            u64::from(joint_flags::STOPPING),
        ),
        (
            "SHARED_INTENT_JOINT_LIMITED",
            u64::from(joint_flags::LIMITED),
        ),
        ("SHARED_INTENT_MAX_OBSTACLES", MAX_OBSTACLES as u64),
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

/// Every difference between what a foreign mirror printed and the Rust layout, both ways.
fn differences(foreign: &BTreeMap<String, u64>, what: &str) -> Vec<String> {
    let rust = rust_layout();
    let mut out = Vec::new();
    for (k, v) in &rust {
        match foreign.get(k) {
            Some(f) if f == v => {}
            Some(f) => out.push(format!("{k}: {what} {f}, Rust {v}")),
            None => out.push(format!("{k}: not printed by {what}")),
        }
    }
    for k in foreign.keys().filter(|k| !rust.contains_key(*k)) {
        out.push(format!("{k}: printed by {what}, unknown to this test"));
    }
    out
}

/// Prints the ctypes mirror's layout in layout_check's format, then `typename <C name> <name>`.
const PYTHON_LAYOUT: &str = r#"
import ctypes, sys
sys.path.insert(0, sys.argv[1])
import shared_intent_ipc as m
for c, cls in [("hand_pose", m.HandPose), ("goal_set", m.GoalSet), ("intent", m.Intent),
               ("command", m.Command), ("robot_state", m.RobotState),
               ("joint_state", m.JointState), ("obstacle_set", m.ObstacleSet)]:
    c = "shared_intent_" + c
    print(c, "size", ctypes.sizeof(cls), "align", ctypes.alignment(cls))
    for name, _ in cls._fields_:
        print(c + "." + name, getattr(cls, name).offset)
    print("typename", c, cls.type_name())
for c, v in [("MAX_GOALS", m.MAX_GOALS), ("NO_GOAL", m.NO_GOAL),
             ("COMMAND_ASSISTED", m.COMMAND_ASSISTED),
             ("COMMAND_INTENT_STALE", m.COMMAND_INTENT_STALE),
             ("COMMAND_SAFE_STOP", m.COMMAND_SAFE_STOP), ("MAX_JOINTS", m.MAX_JOINTS),
             ("JOINT_STOPPING", m.JOINT_STOPPING), ("JOINT_LIMITED", m.JOINT_LIMITED),
             ("MAX_OBSTACLES", m.MAX_OBSTACLES)]:
    print("const", "SHARED_INTENT_" + c, v)
"#;

/// The Python client's ctypes mirror (examples/python/shared_intent_ipc.py, which README.md
/// offers to Python peers) has the same layout, constants and type names.
#[test]
fn the_python_ctypes_mirror_has_the_rust_layout() {
    let Some(python) = common::peers::python() else {
        return;
    };
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/python");
    let out = Process::new(&python)
        .args(["-c", PYTHON_LAYOUT])
        .arg(&dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {python}: {e}"));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    let (names, layout): (Vec<&str>, Vec<&str>) =
        text.lines().partition(|l| l.starts_with("typename "));
    let diff = differences(&parse(&layout.join("\n")), "shared_intent_ipc.py");
    assert!(diff.is_empty(), "{}", diff.join("\n"));
    // SAFETY: type_name only returns the string given in #[type_name].
    let expected = unsafe {
        [
            HandPose::type_name(),
            GoalSet::type_name(),
            Intent::type_name(),
            Command::type_name(),
            RobotState::type_name(),
            JointState::type_name(),
            ObstacleSet::type_name(),
        ]
    };
    let got: Vec<&str> = names
        .iter()
        .map(|l| l.split_whitespace().nth(2).unwrap_or_default())
        .collect();
    assert_eq!(got, expected);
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
    let diff = differences(&c, "layout_check.c");
    assert!(diff.is_empty(), "{}", diff.join("\n"));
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
            (
                Topic::JointState,
                JointState::type_name(),
                "shared_intent_joint_state",
            ),
            (
                Topic::Obstacles,
                ObstacleSet::type_name(),
                "shared_intent_obstacle_set",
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
