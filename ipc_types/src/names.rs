//! Service names. Every topic lives under a prefix so that two pipelines on one machine
//! never collide; each publish-subscribe service has an event service of the same name that
//! its publisher notifies after every send.

/// The prefix used when none is given.
pub const DEFAULT_PREFIX: &str = "shared_intent";

/// The topics of the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Topic {
    HandPose,
    Goals,
    Intent,
    Command,
    RobotState,
    JointState,
    Obstacles,
}

impl Topic {
    pub const ALL: [Topic; 7] = [
        Topic::HandPose,
        Topic::Goals,
        Topic::Intent,
        Topic::Command,
        Topic::RobotState,
        Topic::JointState,
        Topic::Obstacles,
    ];

    /// The name below the prefix.
    pub fn suffix(self) -> &'static str {
        match self {
            Topic::HandPose => "hand_pose",
            Topic::Goals => "goals",
            Topic::Intent => "intent",
            Topic::Command => "command",
            Topic::RobotState => "robot_state",
            Topic::JointState => "joint_state",
            Topic::Obstacles => "obstacles",
        }
    }

    /// History kept for late joiners: the goal set and the obstacles (a set in force, not a
    /// stream).
    pub fn history(self) -> usize {
        match self {
            Topic::Goals | Topic::Obstacles => 1,
            _ => 0,
        }
    }
}

/// The full service names of one pipeline.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    prefix: String,
}

impl ServiceNames {
    /// Refuses prefixes that would make invalid or ambiguous names: empty, with a leading or
    /// trailing '/', with whitespace or control characters, or longer than 200 bytes (service
    /// names are limited to 255).
    pub fn new(prefix: &str) -> Result<Self, crate::ValidationError> {
        let bad = |reason: &'static str| {
            Err(crate::ValidationError::Prefix {
                prefix: prefix.to_string(),
                reason,
            })
        };
        if prefix.is_empty() {
            return bad("is empty");
        }
        if prefix.len() > 200 {
            return bad("is longer than 200 bytes");
        }
        if prefix.starts_with('/') || prefix.ends_with('/') {
            return bad("starts or ends with '/'");
        }
        if prefix.chars().any(|c| c.is_whitespace() || c.is_control()) {
            return bad("contains whitespace or control characters");
        }
        Ok(Self {
            prefix: prefix.to_string(),
        })
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// `PREFIX/topic`, the name of both the publish-subscribe and the event service.
    pub fn of(&self, topic: Topic) -> String {
        format!("{}/{}", self.prefix, topic.suffix())
    }

    /// The node name a service of this pipeline uses, `PREFIX/role`.
    pub fn node(&self, role: &str) -> String {
        format!("{}/{}", self.prefix, role)
    }
}

impl Default for ServiceNames {
    fn default() -> Self {
        Self {
            prefix: DEFAULT_PREFIX.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_prefixed() {
        let n = ServiceNames::new("lab/a").unwrap();
        assert_eq!(n.of(Topic::HandPose), "lab/a/hand_pose");
        assert_eq!(n.of(Topic::RobotState), "lab/a/robot_state");
        assert_eq!(
            ServiceNames::default().of(Topic::Goals),
            "shared_intent/goals"
        );
    }

    #[test]
    fn bad_prefixes_are_refused() {
        for p in ["", "/x", "x/", "a b", "a\tb"] {
            assert!(ServiceNames::new(p).is_err(), "{p:?}");
        }
    }
}
