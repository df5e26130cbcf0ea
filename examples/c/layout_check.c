/* Prints each struct's size, alignment and every field's offset, and the header's constants,
 * one per line, in the form the Rust test tests/c_header.rs compares with the #[repr(C)]
 * types of ipc_types (`cc -std=c11 -I. layout_check.c && ./a.out`):
 *   <type> size <bytes> align <bytes>
 *   <type>.<field> <offset>
 *   const <name> <value>                                                                  */
#include <stddef.h>
#include <stdio.h>
#include <stdalign.h>
#include "shared_intent.h"

#define FIELD(T, f) printf("%s.%s %zu\n", #T, #f, offsetof(T, f))
#define TYPE(T) printf("%s size %zu align %zu\n", #T, sizeof(T), alignof(T))
#define CONST(c) printf("const %s %llu\n", #c, (unsigned long long)(c))

int main(void) {
    TYPE(shared_intent_hand_pose);
    FIELD(shared_intent_hand_pose, seq);
    FIELD(shared_intent_hand_pose, stamp_ns);
    FIELD(shared_intent_hand_pose, position);
    FIELD(shared_intent_hand_pose, orientation);
    FIELD(shared_intent_hand_pose, buttons);
    FIELD(shared_intent_hand_pose, flags);
    TYPE(shared_intent_goal_set);
    FIELD(shared_intent_goal_set, version);
    FIELD(shared_intent_goal_set, count);
    FIELD(shared_intent_goal_set, _pad);
    FIELD(shared_intent_goal_set, ids);
    FIELD(shared_intent_goal_set, positions);
    TYPE(shared_intent_intent);
    FIELD(shared_intent_intent, seq);
    FIELD(shared_intent_intent, stamp_ns);
    FIELD(shared_intent_intent, sent_ns);
    FIELD(shared_intent_intent, goal_set_version);
    FIELD(shared_intent_intent, count);
    FIELD(shared_intent_intent, best);
    FIELD(shared_intent_intent, confidence);
    FIELD(shared_intent_intent, probabilities);
    FIELD(shared_intent_intent, planned_velocity);
    FIELD(shared_intent_intent, method);
    FIELD(shared_intent_intent, flags);
    FIELD(shared_intent_intent, model_version);
    FIELD(shared_intent_intent, model_approaches);
    TYPE(shared_intent_command);
    FIELD(shared_intent_command, seq);
    FIELD(shared_intent_command, stamp_ns);
    FIELD(shared_intent_command, sent_ns);
    FIELD(shared_intent_command, velocity);
    FIELD(shared_intent_command, user_velocity);
    FIELD(shared_intent_command, planned_velocity);
    FIELD(shared_intent_command, alpha);
    FIELD(shared_intent_command, goal_id);
    FIELD(shared_intent_command, flags);
    TYPE(shared_intent_robot_state);
    FIELD(shared_intent_robot_state, seq);
    FIELD(shared_intent_robot_state, stamp_ns);
    FIELD(shared_intent_robot_state, position);
    FIELD(shared_intent_robot_state, velocity);
    TYPE(shared_intent_joint_state);
    FIELD(shared_intent_joint_state, seq);
    FIELD(shared_intent_joint_state, stamp_ns);
    FIELD(shared_intent_joint_state, count);
    FIELD(shared_intent_joint_state, flags);
    FIELD(shared_intent_joint_state, position);
    FIELD(shared_intent_joint_state, velocity);
    TYPE(shared_intent_obstacle_set);
    FIELD(shared_intent_obstacle_set, version);
    FIELD(shared_intent_obstacle_set, count);
    FIELD(shared_intent_obstacle_set, _pad);
    FIELD(shared_intent_obstacle_set, centers);
    FIELD(shared_intent_obstacle_set, radii);
    CONST(SHARED_INTENT_MAX_GOALS);
    CONST(SHARED_INTENT_NO_GOAL);
    CONST(SHARED_INTENT_COMMAND_ASSISTED);
    CONST(SHARED_INTENT_COMMAND_INTENT_STALE);
    CONST(SHARED_INTENT_COMMAND_SAFE_STOP);
    CONST(SHARED_INTENT_MAX_JOINTS);
    CONST(SHARED_INTENT_JOINT_STOPPING);
    CONST(SHARED_INTENT_JOINT_LIMITED);
    CONST(SHARED_INTENT_MAX_OBSTACLES);
    return 0;
}
