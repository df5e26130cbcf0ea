//! Sequence faults on PREFIX/hand_pose: stale and duplicate poses are refused, jumps and a
//! restarted device are accepted and counted; commands stay one per pose, in order.

use crate::common;

use common::hardening::{run_case, Outcome};

fn refused_by_both(case: &str, kind: &str) -> Outcome {
    let o = run_case(case);
    o.expect("infer", kind);
    o.expect("blend", kind);
    for role in ["infer", "blend"] {
        assert!(
            o.report(role)["out_of_order"].as_u64().unwrap_or(0) > 0,
            "{case}: {role} out_of_order"
        );
    }
    // The refused poses were not answered: the actuator sees its commands in order.
    o.expect_none("actuate", "seq_backwards");
    o.expect_none("actuate", "seq_repeat");
    o
}

#[test]
fn seq_backwards() {
    refused_by_both("seq-backwards", "seq_backwards");
}

#[test]
fn seq_repeat() {
    refused_by_both("seq-repeat", "seq_repeat");
}

#[test]
fn seq_jump() {
    let o = run_case("seq-jump");
    o.expect("infer", "seq_jump");
    o.expect("blend", "seq_jump");
    // Each jump skips 4 numbers, counted as missing.
    for role in ["infer", "blend"] {
        let jumps = o.issue(role, "seq_jump");
        assert!(
            o.report(role)["missing"].as_u64().unwrap_or(0) >= 4 * jumps,
            "{role}: {}",
            o.report(role)
        );
        assert_eq!(o.report(role)["invalid"], 0);
    }
}

#[test]
fn seq_restart() {
    let o = run_case("seq-restart");
    o.expect("infer", "seq_restart");
    o.expect("blend", "seq_restart");
    // The commands answer the restarted numbering, so the actuator sees the restart too.
    o.expect("actuate", "seq_restart");
    o.expect_none("blend", "seq_backwards");
}
