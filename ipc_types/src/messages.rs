//! The messages. Field order is part of the contract: never reorder, only append in a new
//! type name.

use iceoryx2::prelude::ZeroCopySend;

/// Most goals a goal set may hold: a table of objects, a shelf, a tool wall (issue 27: 128
/// goals at 1 kHz). The messages that carry goals name it in their type name
/// ([`GOAL_SET_TYPE_NAME`], [`INTENT_TYPE_NAME`]), so a peer written to another capacity (the
/// first contract held 16) is refused by iceoryx2's type check with both names in the error
/// instead of misreading the arrays. Fixed arrays rather than iceoryx2 slices: the messages
/// stay `Copy`, one size per topic, readable by a `ctypes`/C struct, and 128 goals cost 3.6 KB
/// of shared memory a set and 1.1 KB an intent, which zero copy does not move.
pub const MAX_GOALS: usize = 128;

/// The iceoryx2 type name of [`GoalSet`]: the capacity is part of it (see [`MAX_GOALS`]).
pub const GOAL_SET_TYPE_NAME: &str = "shared_intent::GoalSet[128]";
/// The iceoryx2 type name of [`Intent`]: the capacity is part of it (see [`MAX_GOALS`]), and
/// `.v2` names the layout that appended `model_version` and `model_approaches` (1112 bytes; the
/// one before, `shared_intent::Intent[128]`, had 1104), so a peer built on that one is refused
/// by name as well as by size.
pub const INTENT_TYPE_NAME: &str = "shared_intent::Intent.v2[128]";

/// Most spheres an [`ObstacleSet`] holds (in its type name, as [`MAX_GOALS`] is in the goal
/// set's). The same capacity as the core's `assist::MAX_OBSTACLES`.
pub const MAX_OBSTACLES: usize = 16;

/// The iceoryx2 type name of [`ObstacleSet`].
pub const OBSTACLE_SET_TYPE_NAME: &str = "shared_intent::ObstacleSet[16]";

/// What the robot must not enter, pipeline frame: spheres, each inflated by the receivers'
/// own `[obstacles] margin`. Published with history 1 like the goal set (a late joiner gets
/// the current set); a new set replaces the whole of the one in force, an empty one clears
/// it. infer plans round them and scores the goals against the modulated field, actuate
/// holds every command out of their margins.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::ObstacleSet[16]")]
pub struct ObstacleSet {
    /// Increases whenever the set changes.
    pub version: u64,
    /// Valid entries in `centers`/`radii`, at most [`MAX_OBSTACLES`].
    pub count: u32,
    pub _pad: u32,
    /// Metres.
    pub centers: [[f64; 3]; MAX_OBSTACLES],
    /// Metres, positive.
    pub radii: [f64; MAX_OBSTACLES],
}

impl Default for ObstacleSet {
    fn default() -> Self {
        Self {
            version: 0,
            count: 0,
            _pad: 0,
            centers: [[0.0; 3]; MAX_OBSTACLES],
            radii: [0.0; MAX_OBSTACLES],
        }
    }
}

impl ObstacleSet {
    /// A set of `(centre, radius)` spheres; `None` with more than [`MAX_OBSTACLES`].
    pub fn from_spheres(version: u64, spheres: &[([f64; 3], f64)]) -> Option<Self> {
        if spheres.len() > MAX_OBSTACLES {
            return None;
        }
        let mut set = Self {
            version,
            count: spheres.len() as u32,
            ..Self::default()
        };
        for (i, (c, r)) in spheres.iter().enumerate() {
            set.centers[i] = *c;
            set.radii[i] = *r;
        }
        Some(set)
    }

    /// The valid spheres, `(centre, radius)` (bounded by the capacity even before validation).
    pub fn spheres(&self) -> impl Iterator<Item = ([f64; 3], f64)> + '_ {
        let n = (self.count as usize).min(MAX_OBSTACLES);
        self.centers[..n]
            .iter()
            .copied()
            .zip(self.radii[..n].iter().copied())
    }
}

/// "No goal" / "no index" in `u32` fields (`Intent::best`, `Command::goal_id`).
pub const NONE: u32 = u32::MAX;

/// Values of [`Intent::method`]: which predictor produced an intent. Part of the wire
/// contract (other languages decode them), so never renumbered.
pub mod method_codes {
    /// Short-term directionality deviation.
    pub const SDD: u32 = 0;
    /// Short-term path distance (DTW).
    pub const SPD: u32 = 1;
    /// The amnesic baseline.
    pub const AMNESIC: u32 = 2;
    /// The memory-based baseline.
    pub const MEMORY: u32 = 3;
    /// The product of the SDD and SPD posteriors.
    pub const FUSION: u32 = 4;
    /// The window's likelihood under the model's joint density.
    pub const LIKELIHOOD: u32 = 5;
}

/// Bits of [`HandPose::flags`].
pub mod hand_pose_flags {
    /// The device lost tracking; position is the last known one and must not be acted on.
    pub const TRACKING_LOST: u32 = 1 << 0;
}

/// Bits of [`Intent::flags`].
pub mod intent_flags {
    /// The window is not full yet: the posterior is uniform or from too few samples.
    pub const WARMING_UP: u32 = 1 << 0;
    /// Poses were skipped (overrun) before this one; the window still holds them.
    pub const SKIPPED_POSES: u32 = 1 << 1;
    /// The goal set is empty: nothing to predict, `best` is [`super::NONE`].
    pub const NO_GOALS: u32 = 1 << 2;
}

/// Bits of [`Command::flags`].
pub mod command_flags {
    /// α > 0: the command contains planned motion.
    pub const ASSISTED: u32 = 1 << 0;
    /// No usable intent for this pose: the user's command was passed through (α = 0).
    pub const INTENT_STALE: u32 = 1 << 1;
    /// Commands stopped arriving: the actuator commands zero velocity.
    pub const SAFE_STOP: u32 = 1 << 2;
}

/// One sample of the operator's hand (the input device), published at a fixed rate.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::HandPose")]
pub struct HandPose {
    /// Increases by exactly one per pose; gaps mean lost poses.
    pub seq: u64,
    /// CLOCK_MONOTONIC at capture, ns.
    pub stamp_ns: u64,
    /// Metres.
    pub position: [f64; 3],
    /// Unit quaternion x, y, z, w.
    pub orientation: [f64; 4],
    /// Device buttons, one bit each (device-defined).
    pub buttons: u32,
    /// [`hand_pose_flags`].
    pub flags: u32,
}

impl Default for HandPose {
    /// At the origin with the identity orientation.
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            position: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            buttons: 0,
            flags: 0,
        }
    }
}

/// The candidate goals Ω. Published with history 1 so a late joiner gets the current set.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::GoalSet[128]")]
pub struct GoalSet {
    /// Increases whenever the set changes; intents name the version they were computed on.
    pub version: u64,
    /// Valid entries in `ids`/`positions`, at most [`MAX_GOALS`].
    pub count: u32,
    pub _pad: u32,
    /// Caller-chosen identifiers, echoed in [`Command::goal_id`].
    pub ids: [u32; MAX_GOALS],
    /// Metres.
    pub positions: [[f64; 3]; MAX_GOALS],
}

impl Default for GoalSet {
    fn default() -> Self {
        Self {
            version: 0,
            count: 0,
            _pad: 0,
            ids: [0; MAX_GOALS],
            positions: [[0.0; 3]; MAX_GOALS],
        }
    }
}

impl GoalSet {
    /// A goal set from positions, ids 0..n. Returns `None` when there are more than
    /// [`MAX_GOALS`].
    pub fn from_positions(version: u64, positions: &[[f64; 3]]) -> Option<Self> {
        if positions.len() > MAX_GOALS {
            return None;
        }
        let mut set = Self {
            version,
            count: positions.len() as u32,
            ..Self::default()
        };
        for (i, p) in positions.iter().enumerate() {
            set.ids[i] = i as u32;
            set.positions[i] = *p;
        }
        Some(set)
    }

    /// The valid positions (clamped to [`MAX_GOALS`] so a bad count cannot index out of range).
    pub fn valid_positions(&self) -> &[[f64; 3]] {
        &self.positions[..(self.count as usize).min(MAX_GOALS)]
    }
}

/// The inference result for one pose: the posterior over the goals and the planned motion.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::Intent.v2[128]")]
pub struct Intent {
    /// `seq` of the pose this answers.
    pub seq: u64,
    /// `stamp_ns` of the pose this answers.
    pub stamp_ns: u64,
    /// CLOCK_MONOTONIC when this intent was sent, ns.
    pub sent_ns: u64,
    /// [`GoalSet::version`] the posterior refers to.
    pub goal_set_version: u64,
    /// Number of goals; `probabilities` past it are zero.
    pub count: u32,
    /// Index into the goal set of the most probable goal, [`NONE`] for none.
    pub best: u32,
    /// c(G*) = P(G*) − max_{G≠G*} P(G), in [0, 1].
    pub confidence: f64,
    pub probabilities: [f64; MAX_GOALS],
    /// p_T = f̂(ξ_T − G*), m/s; zero when there is no best goal.
    pub planned_velocity: [f64; 3],
    /// Which predictor produced it: one of [`method_codes`] (0 sdd, 1 spd, 2 amnesic, 3 memory, 4 fusion, 5 likelihood).
    pub method: u32,
    /// [`intent_flags`].
    pub flags: u32,
    /// Version of the behaviour model that produced this intent: 0 the model the service
    /// started with, +1 each time online adaptation swapped in a refitted model.
    pub model_version: u32,
    /// Approaches of this user the model has learned from online (0 without adaptation).
    pub model_approaches: u32,
}

impl Default for Intent {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            sent_ns: 0,
            goal_set_version: 0,
            count: 0,
            best: NONE,
            confidence: 0.0,
            probabilities: [0.0; MAX_GOALS],
            planned_velocity: [0.0; 3],
            method: 0,
            flags: 0,
            model_version: 0,
            model_approaches: 0,
        }
    }
}

/// The blended velocity command for the robot, one per pose.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::Command")]
pub struct Command {
    /// `seq` of the pose this answers.
    pub seq: u64,
    /// `stamp_ns` of the pose this answers.
    pub stamp_ns: u64,
    /// CLOCK_MONOTONIC when this command was sent, ns.
    pub sent_ns: u64,
    /// u* = (1 − α) u_T + α p_T, m/s.
    pub velocity: [f64; 3],
    /// u_T, the user's own command, m/s.
    pub user_velocity: [f64; 3],
    /// p_T as the arbitration blended it (paced and shaped: see `assist::Arbitration`), m/s
    /// (zero when none).
    pub planned_velocity: [f64; 3],
    /// α in [0, 1].
    pub alpha: f64,
    /// [`GoalSet::ids`] entry of the predicted goal, [`NONE`] for none.
    pub goal_id: u32,
    /// [`command_flags`].
    pub flags: u32,
}

impl Default for Command {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            sent_ns: 0,
            velocity: [0.0; 3],
            user_velocity: [0.0; 3],
            planned_velocity: [0.0; 3],
            alpha: 0.0,
            goal_id: NONE,
            flags: 0,
        }
    }
}

/// The state of the (simulated) arm after executing a command.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::RobotState")]
pub struct RobotState {
    /// `seq` of the command last executed.
    pub seq: u64,
    /// CLOCK_MONOTONIC of this state, ns.
    pub stamp_ns: u64,
    /// End-effector position, metres.
    pub position: [f64; 3],
    /// End-effector velocity, m/s.
    pub velocity: [f64; 3],
}

/// Most joints a [`JointState`] carries: seven for the Panda, six for a UR; one spare. In the
/// type name ([`JOINT_STATE_TYPE_NAME`]) as the goal capacity is in the goal set's.
pub const MAX_JOINTS: usize = 8;

/// The iceoryx2 type name of [`JointState`].
pub const JOINT_STATE_TYPE_NAME: &str = "shared_intent::JointState[8]";

/// Bits of [`JointState::flags`].
pub mod joint_flags {
    /// A controlled stop is under way (commands stopped arriving).
    pub const STOPPING: u32 = 1 << 0;
    /// A joint limit (velocity, acceleration, jerk or position) held the arm back since the
    /// last state.
    pub const LIMITED: u32 = 1 << 1;
}

/// The joints of the arm after executing a command, beside [`RobotState`]'s end effector.
/// Published by an arm robot only (`robot = "panda"` or an external arm), not by the point.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shared_intent::JointState[8]")]
pub struct JointState {
    /// `seq` of the command last executed.
    pub seq: u64,
    /// CLOCK_MONOTONIC of this state, ns.
    pub stamp_ns: u64,
    /// Joints in use, 1 to [`MAX_JOINTS`]; the entries past it are zero.
    pub count: u32,
    /// [`joint_flags`].
    pub flags: u32,
    /// Joint positions, rad.
    pub position: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s.
    pub velocity: [f64; MAX_JOINTS],
}

impl Default for JointState {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            count: 0,
            flags: 0,
            position: [0.0; MAX_JOINTS],
            velocity: [0.0; MAX_JOINTS],
        }
    }
}
