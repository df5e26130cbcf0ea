/* Prints each struct's size, alignment and field offsets, in the form the Rust layout test
 * of ipc_types compares against (`cc -std=c11 layout_check.c && ./a.out`). */
#include <stddef.h>
#include <stdio.h>
#include <stdalign.h>
#include "shared_intent.h"

#define FIELD(T, f) printf("%s.%s %zu\n", #T, #f, offsetof(T, f))
#define TYPE(T) printf("%s size %zu align %zu\n", #T, sizeof(T), alignof(T))

int main(void) {
    TYPE(shared_intent_hand_pose);
    FIELD(shared_intent_hand_pose, position);
    FIELD(shared_intent_hand_pose, orientation);
    FIELD(shared_intent_hand_pose, buttons);
    TYPE(shared_intent_goal_set);
    FIELD(shared_intent_goal_set, ids);
    FIELD(shared_intent_goal_set, positions);
    TYPE(shared_intent_intent);
    FIELD(shared_intent_intent, confidence);
    FIELD(shared_intent_intent, probabilities);
    FIELD(shared_intent_intent, planned_velocity);
    FIELD(shared_intent_intent, method);
    TYPE(shared_intent_command);
    FIELD(shared_intent_command, velocity);
    FIELD(shared_intent_command, alpha);
    FIELD(shared_intent_command, goal_id);
    TYPE(shared_intent_robot_state);
    FIELD(shared_intent_robot_state, velocity);
    return 0;
}
