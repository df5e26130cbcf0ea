//! Bad hand poses from a foreign device, over real shared memory: each is refused and
//! counted by both pose readers (infer and blend), the stream goes on, and nothing unsafe
//! reaches the actuator (checked for every case by `run_case`).

use crate::common;

use common::hardening::run_case;

fn refused_by_both(case: &str, kind: &str) {
    let o = run_case(case);
    o.expect("infer", kind);
    o.expect("blend", kind);
    for role in ["infer", "blend"] {
        assert!(
            o.report(role)["invalid"].as_u64().unwrap_or(0) > 0,
            "{case}: {role} invalid"
        );
    }
}

#[test]
fn nan_position() {
    refused_by_both("nan-position", "not_finite");
}

#[test]
fn inf_position() {
    refused_by_both("inf-position", "not_finite");
}

#[test]
fn huge_position() {
    refused_by_both("huge-position", "out_of_range");
}

#[test]
fn bad_quaternion() {
    refused_by_both("bad-quaternion", "bad_quaternion");
}

#[test]
fn stamp_future() {
    refused_by_both("stamp-future", "stamp_future");
}

#[test]
fn stamp_past() {
    refused_by_both("stamp-past", "stamp_past");
}

#[test]
fn stamp_zero() {
    refused_by_both("stamp-zero", "stamp_zero");
}

/// A hand at rest has no direction of motion: the poses are accepted and counted, and the
/// posterior stays finite (blend would refuse and count a non-finite intent).
#[test]
fn still() {
    let o = run_case("still");
    o.expect("infer", "at_rest");
    for kind in ["not_finite", "out_of_range", "bad_index"] {
        o.expect_none("blend", kind);
    }
    assert_eq!(o.blend["invalid"], 0, "{}", o.blend);
    assert!(o.infer["sent"].as_u64().unwrap_or(0) > 100, "{}", o.infer);
}

/// Poses flagged tracking lost carry a stale position: infer does not observe them and the
/// command answering each is a hold (zero velocity, α = 0), while the others move on.
#[test]
fn tracking_lost() {
    let o = run_case("tracking-lost");
    o.expect("infer", "tracking_lost");
    o.expect("blend", "tracking_lost");
    // The injector flags every 10th pose (seq 9, 19, …) outside the clean tail.
    let flagged = o.issue("blend", "tracking_lost");
    let holds: Vec<_> = o
        .rows
        .iter()
        .filter(|r| r.seq % 10 == 9 && r.seq < 10 * flagged)
        .collect();
    assert!(!holds.is_empty());
    for r in &holds {
        assert_eq!((r.velocity, r.alpha), ([0.0; 3], 0.0), "{r:?}");
    }
    assert!(
        o.rows
            .iter()
            .any(|r| r.seq % 10 != 9 && r.velocity != [0.0; 3]),
        "the tracked poses still move the arm"
    );
}
