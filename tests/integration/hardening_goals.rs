//! Bad and changing goal sets on PREFIX/goals: invalid sets are refused by both goal
//! readers and the valid set stays in force; a new valid set mid-trajectory is accepted,
//! counted, and never mixed with intents computed on the old one.

use crate::common;

use common::hardening::run_case;

#[test]
fn goal_count() {
    let o = run_case("goal-count");
    o.expect("infer", "goal_count");
    o.expect("blend", "goal_count");
    // The valid set stayed: intents kept matching it.
    o.expect_none("blend", "goal_set_mismatch");
    o.expect_none("blend", "goal_set_changed");
}

#[test]
fn nan_goal() {
    let o = run_case("nan-goal");
    o.expect("infer", "not_finite");
    o.expect("blend", "not_finite");
    o.expect_none("blend", "goal_set_changed");
}

#[test]
fn goals_change() {
    let o = run_case("goals-change");
    o.expect("infer", "goal_set_changed");
    o.expect("blend", "goal_set_changed");
    assert_eq!(o.infer["invalid"], 0);
    assert_eq!(o.blend["invalid"], 0);
    // Commands name only goals of the two sets (ids 0, 1 and 10-12), or none.
    for r in &o.rows {
        assert!(
            [0, 1, 10, 11, 12, i64::from(u32::MAX)].contains(&r.goal_id),
            "{r:?}"
        );
    }
}
