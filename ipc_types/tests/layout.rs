//! The byte layout is the contract with other languages: these numbers are documented in
//! docs/interfaces.md ("Message layouts") and must never change for a given type name.

use std::mem::{align_of, offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;
use ipc_types::*;

#[test]
fn hand_pose_layout() {
    assert_eq!(size_of::<HandPose>(), 80);
    assert_eq!(align_of::<HandPose>(), 8);
    assert_eq!(offset_of!(HandPose, seq), 0);
    assert_eq!(offset_of!(HandPose, stamp_ns), 8);
    assert_eq!(offset_of!(HandPose, position), 16);
    assert_eq!(offset_of!(HandPose, orientation), 40);
    assert_eq!(offset_of!(HandPose, buttons), 72);
    assert_eq!(offset_of!(HandPose, flags), 76);
}

#[test]
fn goal_set_layout() {
    assert_eq!(size_of::<GoalSet>(), 3600);
    assert_eq!(align_of::<GoalSet>(), 8);
    assert_eq!(offset_of!(GoalSet, version), 0);
    assert_eq!(offset_of!(GoalSet, count), 8);
    assert_eq!(offset_of!(GoalSet, _pad), 12);
    assert_eq!(offset_of!(GoalSet, ids), 16);
    assert_eq!(offset_of!(GoalSet, positions), 528);
}

#[test]
fn intent_layout() {
    assert_eq!(size_of::<Intent>(), 1112);
    assert_eq!(align_of::<Intent>(), 8);
    assert_eq!(offset_of!(Intent, seq), 0);
    assert_eq!(offset_of!(Intent, stamp_ns), 8);
    assert_eq!(offset_of!(Intent, sent_ns), 16);
    assert_eq!(offset_of!(Intent, goal_set_version), 24);
    assert_eq!(offset_of!(Intent, count), 32);
    assert_eq!(offset_of!(Intent, best), 36);
    assert_eq!(offset_of!(Intent, confidence), 40);
    assert_eq!(offset_of!(Intent, probabilities), 48);
    assert_eq!(offset_of!(Intent, planned_velocity), 1072);
    assert_eq!(offset_of!(Intent, method), 1096);
    assert_eq!(offset_of!(Intent, flags), 1100);
    assert_eq!(offset_of!(Intent, model_version), 1104);
    assert_eq!(offset_of!(Intent, model_approaches), 1108);
}

#[test]
fn command_layout() {
    assert_eq!(size_of::<Command>(), 112);
    assert_eq!(align_of::<Command>(), 8);
    assert_eq!(offset_of!(Command, seq), 0);
    assert_eq!(offset_of!(Command, stamp_ns), 8);
    assert_eq!(offset_of!(Command, sent_ns), 16);
    assert_eq!(offset_of!(Command, velocity), 24);
    assert_eq!(offset_of!(Command, user_velocity), 48);
    assert_eq!(offset_of!(Command, planned_velocity), 72);
    assert_eq!(offset_of!(Command, alpha), 96);
    assert_eq!(offset_of!(Command, goal_id), 104);
    assert_eq!(offset_of!(Command, flags), 108);
}

#[test]
fn robot_state_layout() {
    assert_eq!(size_of::<RobotState>(), 64);
    assert_eq!(align_of::<RobotState>(), 8);
    assert_eq!(offset_of!(RobotState, seq), 0);
    assert_eq!(offset_of!(RobotState, stamp_ns), 8);
    assert_eq!(offset_of!(RobotState, position), 16);
    assert_eq!(offset_of!(RobotState, velocity), 40);
}

#[test]
fn obstacle_set_layout() {
    assert_eq!(size_of::<ObstacleSet>(), 528);
    assert_eq!(align_of::<ObstacleSet>(), 8);
    assert_eq!(offset_of!(ObstacleSet, version), 0);
    assert_eq!(offset_of!(ObstacleSet, count), 8);
    assert_eq!(offset_of!(ObstacleSet, _pad), 12);
    assert_eq!(offset_of!(ObstacleSet, centers), 16);
    assert_eq!(offset_of!(ObstacleSet, radii), 400);
}

#[test]
fn type_names_are_language_neutral() {
    // SAFETY: type_name only returns the string given in #[type_name].
    unsafe {
        assert_eq!(HandPose::type_name(), "shared_intent::HandPose");
        assert_eq!(GoalSet::type_name(), "shared_intent::GoalSet[128]");
        assert_eq!(Intent::type_name(), "shared_intent::Intent.v2[128]");
        assert_eq!(Command::type_name(), "shared_intent::Command");
        assert_eq!(RobotState::type_name(), "shared_intent::RobotState");
        assert_eq!(GoalSet::type_name(), ipc_types::GOAL_SET_TYPE_NAME);
        assert_eq!(Intent::type_name(), ipc_types::INTENT_TYPE_NAME);
        assert_eq!(ObstacleSet::type_name(), "shared_intent::ObstacleSet[16]");
        assert_eq!(ObstacleSet::type_name(), ipc_types::OBSTACLE_SET_TYPE_NAME);
    }
}

#[test]
fn flag_bits_match_the_issue() {
    assert_eq!(command_flags::ASSISTED, 1);
    assert_eq!(command_flags::INTENT_STALE, 2);
    assert_eq!(command_flags::SAFE_STOP, 4);
    assert_eq!(MAX_GOALS, 128);
    assert_eq!(MAX_OBSTACLES, 16);
    assert_eq!(NONE, u32::MAX);
}
