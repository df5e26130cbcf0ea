/*
 * shared-intent shared-memory contract for C and C++ peers (mirrors the Rust crate
 * `ipc_types`). Every struct is the payload of the iceoryx2 publish-subscribe service
 * `PREFIX/<topic>`; the type name each must be registered with is given beside it, and
 * size and alignment must match exactly or iceoryx2 refuses the connection. After each
 * send, notify the event service of the same name so sleeping readers wake.
 * Units: metres, m/s, nanoseconds of CLOCK_MONOTONIC (ROS REP 103).
 */
#ifndef SHARED_INTENT_H
#define SHARED_INTENT_H

#include <stdint.h>

/* The goal set and the intent hold 128 goals; their type names carry the capacity, so a
 * peer built for another one (the first contract held 16) is refused by iceoryx2. */
#define SHARED_INTENT_MAX_GOALS 128
#define SHARED_INTENT_NO_GOAL 0xFFFFFFFFu
#define SHARED_INTENT_DEFAULT_PREFIX "shared_intent"

/* Command.flags */
#define SHARED_INTENT_COMMAND_ASSISTED (1u << 0)
#define SHARED_INTENT_COMMAND_INTENT_STALE (1u << 1)
#define SHARED_INTENT_COMMAND_SAFE_STOP (1u << 2)

/* JointState: at most this many joints (the type name carries it), and its flags */
#define SHARED_INTENT_MAX_JOINTS 8
#define SHARED_INTENT_JOINT_STOPPING (1u << 0)
#define SHARED_INTENT_JOINT_LIMITED (1u << 1)

/* ObstacleSet: at most this many spheres (the type name carries it) */
#define SHARED_INTENT_MAX_OBSTACLES 16

/* topic "hand_pose", type name "shared_intent::HandPose" */
typedef struct {
    uint64_t seq;      /* +1 per pose */
    uint64_t stamp_ns; /* CLOCK_MONOTONIC at capture */
    double position[3];
    double orientation[4]; /* x, y, z, w */
    uint32_t buttons;
    uint32_t flags;
} shared_intent_hand_pose;

/* topic "goals" (history 1), type name "shared_intent::GoalSet[128]" */
typedef struct {
    uint64_t version;
    uint32_t count;
    uint32_t _pad;
    uint32_t ids[SHARED_INTENT_MAX_GOALS];
    double positions[SHARED_INTENT_MAX_GOALS][3];
} shared_intent_goal_set;

/* topic "intent", type name "shared_intent::Intent.v2[128]" (.v2: the model fields at the end;
 * the 1104-byte layout without them, "shared_intent::Intent[128]", is refused) */
typedef struct {
    uint64_t seq;
    uint64_t stamp_ns;
    uint64_t sent_ns;
    uint64_t goal_set_version;
    uint32_t count;
    uint32_t best; /* index into the goal set, SHARED_INTENT_NO_GOAL for none */
    double confidence;
    double probabilities[SHARED_INTENT_MAX_GOALS];
    double planned_velocity[3];
    uint32_t method;
    uint32_t flags;
    uint32_t model_version;    /* behaviour model: 0 the one infer started with, +1 per online refit */
    uint32_t model_approaches; /* approaches the model learned from online (0 without adaptation) */
} shared_intent_intent;

/* topic "command", type name "shared_intent::Command" */
typedef struct {
    uint64_t seq;
    uint64_t stamp_ns;
    uint64_t sent_ns;
    double velocity[3]; /* u* */
    double user_velocity[3];
    double planned_velocity[3];
    double alpha;
    uint32_t goal_id; /* SHARED_INTENT_NO_GOAL for none */
    uint32_t flags;
} shared_intent_command;

/* topic "robot_state", type name "shared_intent::RobotState" */
typedef struct {
    uint64_t seq;
    uint64_t stamp_ns;
    double position[3];
    double velocity[3];
} shared_intent_robot_state;

/* topic "joint_state", type name "shared_intent::JointState[8]" (published by arm robots) */
typedef struct {
    uint64_t seq;   /* of the command last executed */
    uint64_t stamp_ns;
    uint32_t count; /* joints in use, 1..SHARED_INTENT_MAX_JOINTS */
    uint32_t flags; /* SHARED_INTENT_JOINT_* */
    double position[SHARED_INTENT_MAX_JOINTS]; /* rad */
    double velocity[SHARED_INTENT_MAX_JOINTS]; /* rad/s */
} shared_intent_joint_state;

/* topic "obstacles" (history 1), type name "shared_intent::ObstacleSet[16]": spheres the
 * robot must not enter, each inflated by the receivers' own margin; a new set replaces the
 * one in force, an empty one clears it */
typedef struct {
    uint64_t version;
    uint32_t count; /* spheres in use, 0..SHARED_INTENT_MAX_OBSTACLES */
    uint32_t _pad;
    double centers[SHARED_INTENT_MAX_OBSTACLES][3];
    double radii[SHARED_INTENT_MAX_OBSTACLES]; /* > 0 */
} shared_intent_obstacle_set;

#if defined(__cplusplus)
#define SHARED_INTENT_STATIC_ASSERT static_assert
#else
#define SHARED_INTENT_STATIC_ASSERT _Static_assert
#endif
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_hand_pose) == 80, "HandPose layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_goal_set) == 3600, "GoalSet layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_intent) == 1112, "Intent layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_command) == 112, "Command layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_robot_state) == 64, "RobotState layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_joint_state) == 152, "JointState layout");
SHARED_INTENT_STATIC_ASSERT(sizeof(shared_intent_obstacle_set) == 528, "ObstacleSet layout");

#endif /* SHARED_INTENT_H */
