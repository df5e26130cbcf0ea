//! The messages a stage sees: the contract's seven types behind one enum, so the runner can
//! validate, sequence-check, time and move any of them without knowing which stage it feeds,
//! and a transport can carry them without generics per topic.
//!
//! A closed enum rather than a generic port per type: the pipeline's contract is fixed (the
//! `ipc_types` crate), every transport must carry exactly these seven, and one `match` per
//! message costs nothing beside a µs-scale hop.

use ipc_types::{
    Command, GoalSet, HandPose, Intent, JointState, Limits, ObstacleSet, RobotState, Topic,
    ValidationError,
};

/// One message of the pipeline, copied out of whatever carried it.
// The goal set makes the variants unequal (~0.5 KiB): boxing it would allocate on a
// receive, and moving half a KiB costs ~20 ns beside a hop of µs.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Msg {
    Pose(HandPose),
    Goals(GoalSet),
    Intent(Intent),
    Command(Command),
    State(RobotState),
    Joints(JointState),
    Obstacles(ObstacleSet),
}

impl Msg {
    /// The topic this message travels on.
    pub fn topic(&self) -> Topic {
        match self {
            Msg::Pose(_) => Topic::HandPose,
            Msg::Goals(_) => Topic::Goals,
            Msg::Intent(_) => Topic::Intent,
            Msg::Command(_) => Topic::Command,
            Msg::State(_) => Topic::RobotState,
            Msg::Joints(_) => Topic::JointState,
            Msg::Obstacles(_) => Topic::Obstacles,
        }
    }

    /// The contract's type name, as logs and reports name it.
    pub fn type_name(&self) -> &'static str {
        type_name(self.topic())
    }

    /// The contract's checks (see `ipc_types::validate`).
    #[inline]
    pub fn validate(&self, now_ns: u64, limits: &Limits) -> Result<(), ValidationError> {
        match self {
            Msg::Pose(m) => m.validate(now_ns, limits),
            Msg::Goals(m) => m.validate(limits),
            Msg::Intent(m) => m.validate(now_ns, limits),
            Msg::Command(m) => m.validate(now_ns, limits),
            Msg::State(m) => m.validate(now_ns, limits),
            Msg::Joints(m) => m.validate(now_ns, limits),
            Msg::Obstacles(m) => m.validate(limits),
        }
    }

    /// The pose sequence number and capture stamp the message derives from (`None` for the
    /// goal and obstacle sets, which are versioned, not sequenced).
    #[inline]
    pub fn seq_stamp(&self) -> Option<(u64, u64)> {
        match self {
            Msg::Pose(m) => Some((m.seq, m.stamp_ns)),
            Msg::Goals(_) | Msg::Obstacles(_) => None,
            Msg::Intent(m) => Some((m.seq, m.stamp_ns)),
            Msg::Command(m) => Some((m.seq, m.stamp_ns)),
            Msg::State(m) => Some((m.seq, m.stamp_ns)),
            Msg::Joints(m) => Some((m.seq, m.stamp_ns)),
        }
    }

    /// When the previous stage sent it, for the messages that carry that stamp.
    #[inline]
    pub fn sent_ns(&self) -> Option<u64> {
        match self {
            Msg::Intent(m) => Some(m.sent_ns),
            Msg::Command(m) => Some(m.sent_ns),
            _ => None,
        }
    }

    /// Stamps the send time into the messages that carry one (the runner does this just
    /// before the transport sends, so the hop latency excludes the stage's compute).
    #[inline]
    pub fn stamp_sent(&mut self, now_ns: u64) {
        match self {
            Msg::Intent(m) => m.sent_ns = now_ns,
            Msg::Command(m) => m.sent_ns = now_ns,
            _ => {}
        }
    }
}

/// The contract's type name of the messages on `topic`.
pub fn type_name(topic: Topic) -> &'static str {
    match topic {
        Topic::HandPose => "HandPose",
        Topic::Goals => "GoalSet",
        Topic::Intent => "Intent",
        Topic::Command => "Command",
        Topic::RobotState => "RobotState",
        Topic::JointState => "JointState",
        Topic::Obstacles => "ObstacleSet",
    }
}

/// The iceoryx2 type name of the messages on `topic` (the `#[type_name]` of `ipc_types`).
pub fn type_name_of(topic: Topic) -> &'static str {
    match topic {
        Topic::HandPose => "shared_intent::HandPose",
        Topic::Goals => ipc_types::GOAL_SET_TYPE_NAME,
        Topic::Intent => ipc_types::INTENT_TYPE_NAME,
        Topic::Command => "shared_intent::Command",
        Topic::RobotState => "shared_intent::RobotState",
        Topic::JointState => ipc_types::JOINT_STATE_TYPE_NAME,
        Topic::Obstacles => ipc_types::OBSTACLE_SET_TYPE_NAME,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn send_stamps_go_only_where_the_contract_has_them() {
        let mut m = Msg::Intent(Intent::default());
        m.stamp_sent(42);
        assert_eq!(m.sent_ns(), Some(42));
        let mut p = Msg::Pose(HandPose {
            seq: 3,
            stamp_ns: 9,
            ..HandPose::default()
        });
        p.stamp_sent(42);
        assert_eq!((p.sent_ns(), p.seq_stamp()), (None, Some((3, 9))));
        assert_eq!(Msg::Goals(GoalSet::default()).seq_stamp(), None);
        for t in Topic::ALL {
            assert!(!type_name(t).is_empty());
            assert!(type_name_of(t).starts_with(&format!("shared_intent::{}", type_name(t))));
        }
        use iceoryx2::prelude::ZeroCopySend;
        // SAFETY: type_name only returns the string given in #[type_name].
        let actual = unsafe {
            [
                HandPose::type_name(),
                GoalSet::type_name(),
                Intent::type_name(),
                ipc_types::Command::type_name(),
                ipc_types::RobotState::type_name(),
                JointState::type_name(),
            ]
        };
        let named: Vec<&str> = [
            Topic::HandPose,
            Topic::Goals,
            Topic::Intent,
            Topic::Command,
            Topic::RobotState,
            Topic::JointState,
        ]
        .into_iter()
        .map(type_name_of)
        .collect();
        assert_eq!(named, actual);
    }
}
