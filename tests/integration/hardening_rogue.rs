//! A rogue process writing bad intents on PREFIX/intent (read by blend) or bad commands on
//! PREFIX/command (read by the actuator): each is refused and counted by its reader, the
//! real stream goes on, and the arm never gets a non-finite or too fast command.

use crate::common;

use common::hardening::run_case;

fn refused(case: &str, role: &str, kind: &str) {
    let o = run_case(case);
    o.expect(role, kind);
}

#[test]
fn intent_nan() {
    refused("intent-nan", "blend", "not_finite");
}

#[test]
fn intent_best() {
    refused("intent-best", "blend", "bad_index");
}

#[test]
fn intent_confidence() {
    refused("intent-confidence", "blend", "out_of_range");
}

#[test]
fn intent_plan() {
    refused("intent-plan", "blend", "not_finite");
}

#[test]
fn intent_sum() {
    refused("intent-sum", "blend", "out_of_range");
}

/// Valid in itself, but computed on a goal set blend does not have: never blended.
#[test]
fn intent_version() {
    refused("intent-version", "blend", "goal_set_mismatch");
}

#[test]
fn command_nan() {
    refused("command-nan", "actuate", "not_finite");
}

#[test]
fn command_huge() {
    refused("command-huge", "actuate", "out_of_range");
}

#[test]
fn command_alpha() {
    refused("command-alpha", "actuate", "out_of_range");
}

/// 5 m/s passes the plausibility bounds (100 m/s) but not the configured speed limit.
#[test]
fn command_fast() {
    refused("command-fast", "actuate", "speed_limit");
}
