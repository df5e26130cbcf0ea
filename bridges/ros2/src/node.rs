//! The DDS side: one ROS 2 node (`ros2-client` over RustDDS) with the bridge's topics, QoS
//! and types. Opening it is all this file does; what flows through the readers and writers
//! is the transport's ([`super::transport`]) and the stage's ([`super::stage`]) business.
//!
//! QoS, as ROS 2 users expect them:
//! - hand pose / twist in: sensor data (best effort, volatile, keep last 5) — a late pose is
//!   worthless, a retransmitted one worse than none;
//! - goals and obstacles in: reliable, transient local, keep last 1 — a bridge started
//!   after the publisher still gets the current set, as with a latched topic;
//! - command, intent, markers, diagnostics out: reliable, volatile, keep last 10 (a reliable
//!   writer serves both reliable and best-effort readers, so MoveIt Servo, RViz and
//!   `ros2 topic echo` all match with their defaults).

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, QosProfile,
    Subscription,
};

use super::config::Ros2Config;
use super::msgs::{
    DiagnosticArray, Float64MultiArray, MarkerArray, PoseArray, PoseStamped, TwistStamped,
};

/// A failure to bring the ROS 2 side up, naming what could not be created.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("ROS 2: cannot create the DDS participant on domain {domain}: {detail}")]
    Participant { domain: u16, detail: String },
    #[error("ROS 2: {what} {name:?}: {detail}")]
    Entity {
        what: &'static str,
        name: String,
        detail: String,
    },
}

/// The readers the transport polls.
pub struct Inputs {
    pub pose: Subscription<PoseStamped>,
    pub twist: Option<Subscription<TwistStamped>>,
    pub goals: Subscription<PoseArray>,
    pub obstacles: Option<Subscription<MarkerArray>>,
    pub pose_topic: String,
    pub twist_topic: String,
    pub goals_topic: String,
    pub obstacles_topic: String,
}

/// The writers the stage publishes on.
pub struct Outputs {
    pub command: Publisher<TwistStamped>,
    pub intent: Publisher<Float64MultiArray>,
    pub markers: Publisher<MarkerArray>,
    pub diagnostics: Publisher<DiagnosticArray>,
}

/// A topic the bridge reads, for the type-mismatch check: its DDS name and the DDS type a
/// writer on it must have.
#[derive(Debug, Clone)]
pub struct Expected {
    pub ros_name: String,
    pub dds_topic: String,
    pub dds_type: String,
}

/// The node and what lives as long as it.
pub struct RosNode {
    pub context: Context,
    /// Kept alive: dropping the node retracts its readers and writers from the graph.
    pub node: Node,
    pub expected: Vec<Expected>,
}

fn sensor_data() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 5 })
}

fn latched() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

fn output() -> QosProfile {
    // A full send window fails the write at once instead of stalling the pipeline.
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

fn name(full: &str) -> Result<Name, NodeError> {
    Name::parse(full).map_err(|e| NodeError::Entity {
        what: "topic name",
        name: full.into(),
        detail: format!("{e:?}"),
    })
}

/// Opens the node: participant on `cfg.domain_id` (loopback only with
/// `cfg.localhost_only`), its readers and writers.
pub fn open(cfg: &Ros2Config) -> Result<(RosNode, Inputs, Outputs), NodeError> {
    let mut dpb = DomainParticipantBuilder::new(cfg.domain_id);
    if cfg.localhost_only {
        // Multicast, unicast locators and discovery announcements on loopback only: nothing
        // leaves the host, as with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
        dpb = dpb.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let participant = dpb.build().map_err(|e| NodeError::Participant {
        domain: cfg.domain_id,
        detail: e.to_string(),
    })?;
    let context =
        Context::from_domain_participant(participant).map_err(|e| NodeError::Participant {
            domain: cfg.domain_id,
            detail: e.to_string(),
        })?;
    let ns = cfg.namespace.trim_end_matches('/');
    let ns = if ns.is_empty() { "/" } else { ns };
    let node_name = NodeName::new(ns, "bridge").map_err(|e| NodeError::Entity {
        what: "node name",
        name: format!("{ns}/bridge"),
        detail: format!("{e:?}"),
    })?;
    let mut node = context
        .new_node(node_name, NodeOptions::new().enable_rosout(false))
        .map_err(|e| NodeError::Entity {
            what: "node",
            name: format!("{ns}/bridge"),
            detail: format!("{e:?}"),
        })?;
    let mut expected = Vec::new();
    let mut topic =
        |node: &mut Node, full: &str, pkg: &str, ty: &str, qos: &QosProfile, read: bool| {
            let t = node
                .create_topic(&name(full)?, MessageTypeName::new(pkg, ty), qos)
                .map_err(|e| NodeError::Entity {
                    what: "topic",
                    name: full.into(),
                    detail: e.to_string(),
                })?;
            if read {
                expected.push(Expected {
                    ros_name: full.into(),
                    dds_topic: format!("rt{full}"),
                    dds_type: format!("{pkg}::msg::dds_::{ty}_"),
                });
            }
            Ok::<_, NodeError>(t)
        };
    let sub_err = |full: &str| {
        let full = full.to_string();
        move |e: ros2_client::CreateError| NodeError::Entity {
            what: "subscription",
            name: full,
            detail: e.to_string(),
        }
    };
    let pub_err = |full: &str| {
        let full = full.to_string();
        move |e: ros2_client::CreateError| NodeError::Entity {
            what: "publisher",
            name: full,
            detail: e.to_string(),
        }
    };
    let pose_topic = cfg.full_name(&cfg.hand_pose_topic);
    let t = topic(
        &mut node,
        &pose_topic,
        "geometry_msgs",
        "PoseStamped",
        &sensor_data(),
        true,
    )?;
    let pose = node
        .create_subscription(&t, Some(sensor_data()))
        .map_err(sub_err(&pose_topic))?;
    let twist_topic = if cfg.hand_twist_topic.is_empty() {
        String::new()
    } else {
        cfg.full_name(&cfg.hand_twist_topic)
    };
    let twist = if twist_topic.is_empty() {
        None
    } else {
        let t = topic(
            &mut node,
            &twist_topic,
            "geometry_msgs",
            "TwistStamped",
            &sensor_data(),
            true,
        )?;
        Some(
            node.create_subscription(&t, Some(sensor_data()))
                .map_err(sub_err(&twist_topic))?,
        )
    };
    let goals_topic = cfg.full_name(&cfg.goals_topic);
    let t = topic(
        &mut node,
        &goals_topic,
        "geometry_msgs",
        "PoseArray",
        &latched(),
        true,
    )?;
    let goals = node
        .create_subscription(&t, Some(latched()))
        .map_err(sub_err(&goals_topic))?;
    let obstacles_topic = if cfg.obstacles_topic.is_empty() {
        String::new()
    } else {
        cfg.full_name(&cfg.obstacles_topic)
    };
    let obstacles = if obstacles_topic.is_empty() {
        None
    } else {
        let t = topic(
            &mut node,
            &obstacles_topic,
            "visualization_msgs",
            "MarkerArray",
            &latched(),
            true,
        )?;
        Some(
            node.create_subscription(&t, Some(latched()))
                .map_err(sub_err(&obstacles_topic))?,
        )
    };
    let mut out = |node: &mut Node, rel: &str, pkg: &str, ty: &str| {
        let full = cfg.full_name(rel);
        let t = topic(node, &full, pkg, ty, &output(), false)?;
        Ok::<_, NodeError>((t, full))
    };
    let (t, n) = out(
        &mut node,
        &cfg.command_topic,
        "geometry_msgs",
        "TwistStamped",
    )?;
    let command = node
        .create_publisher(&t, Some(output()))
        .map_err(pub_err(&n))?;
    let (t, n) = out(
        &mut node,
        &cfg.intent_topic,
        "std_msgs",
        "Float64MultiArray",
    )?;
    let intent = node
        .create_publisher(&t, Some(output()))
        .map_err(pub_err(&n))?;
    let (t, n) = out(
        &mut node,
        &cfg.markers_topic,
        "visualization_msgs",
        "MarkerArray",
    )?;
    let markers = node
        .create_publisher(&t, Some(output()))
        .map_err(pub_err(&n))?;
    let (t, n) = out(
        &mut node,
        &cfg.diagnostics_topic,
        "diagnostic_msgs",
        "DiagnosticArray",
    )?;
    let diagnostics = node
        .create_publisher(&t, Some(output()))
        .map_err(pub_err(&n))?;
    Ok((
        RosNode {
            context,
            node,
            expected,
        },
        Inputs {
            pose,
            twist,
            goals,
            obstacles,
            pose_topic,
            twist_topic,
            goals_topic,
            obstacles_topic,
        },
        Outputs {
            command,
            intent,
            markers,
            diagnostics,
        },
    ))
}

impl RosNode {
    /// Writers on our input topics whose type is not the one we read: (topic, their type,
    /// ours). DDS never delivers their samples to us, so this is the only way to notice.
    pub fn mismatched_writers(&self) -> Vec<(String, String, String)> {
        let writers = self.context.domain_participant().discovered_writers();
        let mut out = Vec::new();
        for w in writers {
            let d = &w.publication_topic_data;
            for e in &self.expected {
                if d.topic_name == e.dds_topic && d.type_name != e.dds_type {
                    out.push((e.ros_name.clone(), d.type_name.clone(), e.dds_type.clone()));
                }
            }
        }
        out
    }
}
