//! The `[ros2]` section of the pipeline's TOML: which ROS 2 topics the bridge speaks, in which
//! frame, and how it judges what arrives. Plain data (no DDS), so a config file with a
//! `[ros2]` section parses in every build, with or without the `ros2` feature.

use serde::{Deserialize, Serialize};

/// The bridge's settings. Topic names are relative to `namespace` unless they start with `/`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Config {
    /// DDS domain (`ROS_DOMAIN_ID`), 0..=232: peers on other domains are not seen.
    pub domain_id: u16,
    /// Namespace of the bridge's topics (REP 144 style, starting with `/`).
    pub namespace: String,
    /// Talk over the loopback interface only, as ROS 2's
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`: no peer on another host sees the bridge.
    pub localhost_only: bool,
    /// The frame of every position in and out (REP 105 name; REP 103: metres, m/s). Input
    /// in another frame is refused: the bridge does not transform.
    pub frame_id: String,
    /// In: `geometry_msgs/PoseStamped`, sensor-data QoS (best effort, keep last 5).
    pub hand_pose_topic: String,
    /// In, alternative: `geometry_msgs/TwistStamped` of a velocity device (spacemouse),
    /// integrated into a virtual hand in `workspace_min..workspace_max`. Empty: off.
    pub hand_twist_topic: String,
    /// In: `geometry_msgs/PoseArray`, reliable, transient local (late joiners get the set).
    pub goals_topic: String,
    /// Goal ids for the array's entries, in order; empty: the array index.
    pub goal_ids: Vec<u32>,
    /// In: `visualization_msgs/MarkerArray` of SPHERE markers (Jazzy layout), the whole
    /// obstacle set in one array; reliable, transient local. Empty: off (the obstacles are
    /// the config's `[obstacles]` or another writer's on `PREFIX/obstacles`).
    pub obstacles_topic: String,
    /// Out: `geometry_msgs/TwistStamped` u* (MoveIt Servo `delta_twist_cmds`, speed units).
    pub command_topic: String,
    /// Out: `std_msgs/Float64MultiArray` posterior (layout in `convert`, with the `dds` feature).
    pub intent_topic: String,
    /// Out: `visualization_msgs/MarkerArray` (Jazzy layout).
    pub markers_topic: String,
    /// Most marker arrays per second (RViz needs no more than its frame rate).
    pub markers_hz: f64,
    /// Out: `diagnostic_msgs/DiagnosticArray` at 1 Hz.
    pub diagnostics_topic: String,
    /// Virtual hand box (metres, `frame_id`) for `hand_twist_topic`.
    pub workspace_min: [f64; 3],
    pub workspace_max: [f64; 3],
    /// Where the virtual hand starts, and returns to after `twist_reset_s` of silence.
    pub twist_home: [f64; 3],
    pub twist_reset_s: f64,
}

impl Default for Ros2Config {
    fn default() -> Self {
        Self {
            domain_id: 0,
            namespace: "/shared_intent".into(),
            localhost_only: false,
            frame_id: "world".into(),
            hand_pose_topic: "hand_pose".into(),
            hand_twist_topic: String::new(),
            goals_topic: "goals".into(),
            goal_ids: Vec::new(),
            obstacles_topic: "obstacles".into(),
            command_topic: "command".into(),
            intent_topic: "intent".into(),
            markers_topic: "markers".into(),
            markers_hz: 30.0,
            diagnostics_topic: "/diagnostics".into(),
            workspace_min: [-1.0, -1.0, 0.0],
            workspace_max: [1.0, 1.0, 1.0],
            twist_home: [0.0, 0.0, 0.3],
            twist_reset_s: 1.0,
        }
    }
}

impl Ros2Config {
    /// The field that is wrong and why.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.domain_id > 232 {
            return Err((
                "ros2.domain_id",
                format!("must be in 0..=232, got {}", self.domain_id),
            ));
        }
        if !self.namespace.starts_with('/') {
            return Err(("ros2.namespace", "must start with '/'".into()));
        }
        let names: [(&'static str, &str); 6] = [
            ("ros2.namespace", &self.namespace),
            ("ros2.hand_pose_topic", &self.hand_pose_topic),
            ("ros2.goals_topic", &self.goals_topic),
            ("ros2.command_topic", &self.command_topic),
            ("ros2.intent_topic", &self.intent_topic),
            ("ros2.markers_topic", &self.markers_topic),
        ];
        for (field, name) in names.into_iter().chain([
            ("ros2.diagnostics_topic", self.diagnostics_topic.as_str()),
            ("ros2.hand_twist_topic", self.hand_twist_topic.as_str()),
        ]) {
            let ok = name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
            let required = field != "ros2.hand_twist_topic";
            if (required && name.trim_matches('/').is_empty()) || !ok || name.contains("//") {
                return Err((
                    field,
                    format!("{name:?} is not a ROS 2 name (letters, digits, '_' and '/')"),
                ));
            }
        }
        if self.frame_id.is_empty() {
            return Err(("ros2.frame_id", "must not be empty".into()));
        }
        if !(self.markers_hz.is_finite() && self.markers_hz > 0.0) {
            return Err(("ros2.markers_hz", "must be positive".into()));
        }
        if !(self.twist_reset_s.is_finite() && self.twist_reset_s > 0.0) {
            return Err(("ros2.twist_reset_s", "must be positive".into()));
        }
        for k in 0..3 {
            let (lo, hi, home) = (
                self.workspace_min[k],
                self.workspace_max[k],
                self.twist_home[k],
            );
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err((
                    "ros2.workspace_min",
                    "must be finite and below ros2.workspace_max on every axis".into(),
                ));
            }
            if !(lo..=hi).contains(&home) {
                return Err((
                    "ros2.twist_home",
                    "must lie inside the workspace box".into(),
                ));
            }
        }
        if self.goal_ids.len() > ipc_types::MAX_GOALS {
            return Err((
                "ros2.goal_ids",
                format!("at most MAX_GOALS = {} ids", ipc_types::MAX_GOALS),
            ));
        }
        Ok(())
    }

    /// The full topic name of `name` (relative names go under the namespace).
    pub fn full_name(&self, name: &str) -> String {
        if name.starts_with('/') {
            name.to_string()
        } else {
            format!("{}/{name}", self.namespace.trim_end_matches('/'))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_names_resolve_under_the_namespace() {
        let c = Ros2Config::default();
        assert_eq!(c.validate(), Ok(()));
        assert_eq!(c.full_name(&c.hand_pose_topic), "/shared_intent/hand_pose");
        assert_eq!(c.full_name(&c.diagnostics_topic), "/diagnostics");
    }

    #[test]
    fn bad_values_name_their_field() {
        let mut c = Ros2Config {
            domain_id: 300,
            ..Ros2Config::default()
        };
        assert_eq!(c.validate().unwrap_err().0, "ros2.domain_id");
        c.domain_id = 0;
        c.command_topic = "bad name".into();
        assert_eq!(c.validate().unwrap_err().0, "ros2.command_topic");
        c.command_topic = "command".into();
        c.twist_home = [5.0, 0.0, 0.0];
        assert_eq!(c.validate().unwrap_err().0, "ros2.twist_home");
    }
}
