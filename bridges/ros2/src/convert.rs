//! ROS 2 messages ↔ the pipeline's contract, and the checks at that border. Pure: no DDS, no
//! clock reads (the caller passes the times), so every refusal is unit-tested with plain
//! values.
//!
//! What is refused, and why each is judged here rather than only by the contract's
//! validation behind it: a wrong `frame_id` and an unreadable stamp exist only in the ROS
//! message; freshness is judged in ROS time against our system clock on arrival, so the log
//! line names the topic and the stamp the peer sent, not a converted one. Non-finite values
//! are refused here too (naming the topic and field), and the contract's validation in the
//! runner checks again whatever passes.

use ipc_types::{
    Command, GoalSet, HandPose, Intent, IssueKind, Limits, ObstacleSet, MAX_GOALS, MAX_OBSTACLES,
    NONE,
};

use super::msgs::{
    marker_action, marker_type, Float64MultiArray, Header, MarkerArray, MultiArrayDimension,
    MultiArrayLayout, PoseArray, PoseStamped, Time, Twist, TwistStamped, Vector3,
};
use super::time;

/// Why one ROS message was refused: the counter it goes to and a line naming the topic,
/// the field and the value.
#[derive(Debug, Clone, PartialEq)]
pub struct Refusal {
    pub kind: IssueKind,
    /// The message type, as the log line names it.
    pub message: &'static str,
    pub detail: String,
}

impl Refusal {
    pub fn new(kind: IssueKind, message: &'static str, detail: String) -> Self {
        Self {
            kind,
            message,
            detail,
        }
    }
}

/// How a message's header is judged: the frame it must be in, the freshness limits, and the
/// moment of arrival in ROS time.
#[derive(Debug, Clone, Copy)]
pub struct Arrival<'a> {
    pub topic: &'a str,
    pub frame_id: &'a str,
    pub now_ros_ns: i64,
    pub limits: &'a Limits,
}

impl Arrival<'_> {
    /// The header's stamp in ns of ROS time, if the frame is ours and the stamp fresh.
    pub fn judge(&self, message: &'static str, h: &Header) -> Result<i64, Refusal> {
        let topic = self.topic;
        if h.frame_id != self.frame_id {
            return Err(Refusal::new(
                IssueKind::Other,
                message,
                format!(
                    "{topic}: header.frame_id {:?} is not the configured frame {:?} (the bridge does not transform)",
                    h.frame_id, self.frame_id
                ),
            ));
        }
        let Some(ns) = time::to_ns(h.stamp) else {
            return Err(Refusal::new(
                IssueKind::Other,
                message,
                format!(
                    "{topic}: header.stamp.nanosec = {} is not below 10^9",
                    h.stamp.nanosec
                ),
            ));
        };
        if ns == 0 {
            return Err(Refusal::new(
                IssueKind::StampZero,
                message,
                format!(
                    "{topic}: header.stamp is zero (the publisher does not stamp its messages)"
                ),
            ));
        }
        let age = self.now_ros_ns - ns;
        if age > self.limits.max_age_ns as i64 {
            return Err(Refusal::new(
                IssueKind::StampPast,
                message,
                format!(
                    "{topic}: header.stamp {}.{:09} s is {:.3} s old (limit {:.3} s)",
                    h.stamp.sec,
                    h.stamp.nanosec,
                    age as f64 * 1e-9,
                    self.limits.max_age_ns as f64 * 1e-9
                ),
            ));
        }
        if -age > self.limits.max_future_ns as i64 {
            return Err(Refusal::new(
                IssueKind::StampFuture,
                message,
                format!(
                    "{topic}: header.stamp {}.{:09} s is {:.3} s in the future (limit {:.3} s; are the clocks synchronised?)",
                    h.stamp.sec,
                    h.stamp.nanosec,
                    -age as f64 * 1e-9,
                    self.limits.max_future_ns as f64 * 1e-9
                ),
            ));
        }
        Ok(ns)
    }
}

fn finite(topic: &str, message: &'static str, field: &str, values: &[f64]) -> Result<(), Refusal> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(Refusal::new(
            IssueKind::NotFinite,
            message,
            format!("{topic}: {field} holds {v}"),
        )),
    }
}

/// A `PoseStamped` as a hand pose (seq 0: the stage numbers what it forwards), its stamp on
/// CLOCK_MONOTONIC with `offset` (see [`time`]).
pub fn hand_pose(m: &PoseStamped, at: &Arrival, offset: i64) -> Result<HandPose, Refusal> {
    const M: &str = "PoseStamped";
    let ns = at.judge(M, &m.header)?;
    let p = m.pose.position;
    let q = m.pose.orientation;
    finite(at.topic, M, "pose.position", &[p.x, p.y, p.z])?;
    finite(at.topic, M, "pose.orientation", &[q.x, q.y, q.z, q.w])?;
    Ok(HandPose {
        seq: 0,
        stamp_ns: time::ros_to_monotonic(ns, offset),
        position: p.to_array(),
        orientation: [q.x, q.y, q.z, q.w],
        buttons: 0,
        flags: 0,
    })
}

/// A `PoseArray` as the goal set (positions only: goals are points), ids from `ids` or the
/// array index. `version` is the caller's.
pub fn goal_set(
    m: &PoseArray,
    at: &Arrival,
    ids: &[u32],
    version: u64,
) -> Result<GoalSet, Refusal> {
    const M: &str = "PoseArray";
    // Goals are latched (transient local): only the frame and a readable stamp are judged.
    let topic = at.topic;
    judge_latched(at, M, &m.header)?;
    if m.poses.len() > MAX_GOALS {
        return Err(Refusal::new(
            IssueKind::GoalCount,
            M,
            format!(
                "{topic}: {} poses exceed MAX_GOALS = {MAX_GOALS}",
                m.poses.len()
            ),
        ));
    }
    if !ids.is_empty() && ids.len() < m.poses.len() {
        return Err(Refusal::new(
            IssueKind::GoalCount,
            M,
            format!(
                "{topic}: {} poses but only {} ids in ros2.goal_ids",
                m.poses.len(),
                ids.len()
            ),
        ));
    }
    let mut set = GoalSet {
        version,
        count: m.poses.len() as u32,
        ..GoalSet::default()
    };
    for (i, pose) in m.poses.iter().enumerate() {
        let p = pose.position;
        finite(topic, M, &format!("poses[{i}].position"), &[p.x, p.y, p.z])?;
        set.positions[i] = p.to_array();
        set.ids[i] = ids.get(i).copied().unwrap_or(i as u32);
    }
    Ok(set)
}

/// A latched message's header: its frame must be ours and its stamp readable, but its age
/// is not judged (a set published minutes ago is still the set), and a zero stamp (RViz's
/// "the latest") is allowed.
fn judge_latched(at: &Arrival, message: &'static str, h: &Header) -> Result<(), Refusal> {
    let relaxed = Limits {
        max_age_ns: u64::MAX / 2,
        max_future_ns: u64::MAX / 2,
        ..*at.limits
    };
    match (Arrival {
        limits: &relaxed,
        ..*at
    })
    .judge(message, h)
    {
        Ok(_) => Ok(()),
        Err(r) if r.kind == IssueKind::StampZero => Ok(()),
        Err(r) => Err(r),
    }
}

/// A `MarkerArray` of spheres as the obstacle set, the whole set in one array (as the goal
/// set is one `PoseArray`): markers are taken in order, an ADD (or MODIFY, the same value)
/// of a `SPHERE` puts the sphere `(ns, id)` in — its centre `pose.position`, its radius half
/// the scale, which must be equal on the three axes — a DELETE takes `(ns, id)` out, a
/// DELETEALL empties what came before it (RViz's meaning of each). Anything else (a cube, a
/// stretched sphere, an unknown action) refuses the whole array, naming the marker: half a
/// scene is not a safe scene. `lifetime` is ignored: an obstacle stays until a later array
/// leaves it out, because an obstacle that expired on its own would let the robot through
/// it. `version` is the caller's.
pub fn obstacle_set(m: &MarkerArray, at: &Arrival, version: u64) -> Result<ObstacleSet, Refusal> {
    const M: &str = "MarkerArray";
    let topic = at.topic;
    let mut spheres: Vec<(&str, i32, [f64; 3], f64)> = Vec::with_capacity(m.markers.len());
    for (i, k) in m.markers.iter().enumerate() {
        let field = |f: &str| format!("markers[{i}].{f}");
        let bad = |what: String| Refusal::new(IssueKind::OutOfRange, M, format!("{topic}: {what}"));
        match k.action {
            marker_action::DELETEALL => {
                spheres.clear();
                continue;
            }
            marker_action::DELETE => {
                spheres.retain(|s| (s.0, s.1) != (k.ns.as_str(), k.id));
                continue;
            }
            marker_action::ADD => {}
            a => {
                return Err(bad(format!(
                    "{} = {a} is not ADD (0), DELETE (2) or DELETEALL (3)",
                    field("action")
                )))
            }
        }
        judge_latched(at, M, &k.header)
            .map_err(|r| Refusal::new(r.kind, M, format!("{} ({})", r.detail, field("header"))))?;
        if k.type_ != marker_type::SPHERE {
            return Err(bad(format!(
                "{} = {} is not SPHERE (2): the bridge takes obstacles as spheres",
                field("type"),
                k.type_
            )));
        }
        let p = k.pose.position;
        let d = k.scale;
        finite(topic, M, &field("pose.position"), &[p.x, p.y, p.z])?;
        finite(topic, M, &field("scale"), &[d.x, d.y, d.z])?;
        let sphere =
            d.x > 0.0 && (d.y - d.x).abs() <= 1e-9 * d.x && (d.z - d.x).abs() <= 1e-9 * d.x;
        if !sphere {
            return Err(bad(format!(
                "{} = ({}, {}, {}) is not a sphere's diameter (equal and positive on the three axes)",
                field("scale"),
                d.x,
                d.y,
                d.z
            )));
        }
        spheres.retain(|s| (s.0, s.1) != (k.ns.as_str(), k.id));
        spheres.push((k.ns.as_str(), k.id, p.to_array(), d.x / 2.0));
    }
    let list: Vec<([f64; 3], f64)> = spheres.iter().map(|s| (s.2, s.3)).collect();
    ObstacleSet::from_spheres(version, &list).ok_or_else(|| {
        Refusal::new(
            IssueKind::OutOfRange,
            M,
            format!(
                "{topic}: {} spheres exceed MAX_OBSTACLES = {MAX_OBSTACLES}",
                list.len()
            ),
        )
    })
}

/// A velocity device's hand: `TwistStamped` linear velocities integrated into a position
/// held inside a box. Its reset: after `reset_ns` without a twist the hand returns home, so
/// a device that was put down starts the next approach from a known place.
#[derive(Debug, Clone)]
pub struct VirtualHand {
    min: [f64; 3],
    max: [f64; 3],
    home: [f64; 3],
    reset_ns: u64,
    position: [f64; 3],
    last_ns: Option<i64>,
}

/// Longest step integrated at once: a gap in the twist stream must not jump the hand.
const MAX_STEP_NS: i64 = 100_000_000;

impl VirtualHand {
    pub fn new(min: [f64; 3], max: [f64; 3], home: [f64; 3], reset_s: f64) -> Self {
        Self {
            min,
            max,
            home,
            reset_ns: (reset_s * 1e9) as u64,
            position: home,
            last_ns: None,
        }
    }

    pub fn position(&self) -> [f64; 3] {
        self.position
    }

    /// Integrates one twist (by its stamps' spacing, at most [`MAX_STEP_NS`] per step) and
    /// returns the hand pose at its stamp.
    pub fn step(
        &mut self,
        m: &TwistStamped,
        at: &Arrival,
        offset: i64,
    ) -> Result<HandPose, Refusal> {
        const M: &str = "TwistStamped";
        let ns = at.judge(M, &m.header)?;
        let v = m.twist.linear;
        finite(at.topic, M, "twist.linear", &[v.x, v.y, v.z])?;
        let dt_ns = match self.last_ns {
            Some(last) if ns - last > self.reset_ns as i64 => {
                self.position = self.home;
                0
            }
            Some(last) => (ns - last).clamp(0, MAX_STEP_NS),
            None => 0,
        };
        if self.last_ns.is_none_or(|last| ns > last) {
            self.last_ns = Some(ns);
        }
        let dt = dt_ns as f64 * 1e-9;
        for (k, d) in v.to_array().iter().enumerate() {
            self.position[k] = (self.position[k] + d * dt).clamp(self.min[k], self.max[k]);
        }
        Ok(HandPose {
            stamp_ns: time::ros_to_monotonic(ns, offset),
            position: self.position,
            ..HandPose::default()
        })
    }
}

/// u* as MoveIt Servo's `delta_twist_cmds` in speed units: linear m/s, angular zero (the
/// pipeline plans positions only), stamped with the source pose's own stamp.
pub fn command_twist(c: &Command, stamp: Time, frame_id: &str) -> TwistStamped {
    TwistStamped {
        header: Header {
            stamp,
            frame_id: frame_id.to_string(),
        },
        twist: Twist {
            linear: Vector3::from_array(c.velocity),
            angular: Vector3::default(),
        },
    }
}

/// The stop command: zero twist.
pub fn stop_twist(stamp: Time, frame_id: &str) -> TwistStamped {
    command_twist(&Command::default(), stamp, frame_id)
}

/// Values after the probabilities in the intent array.
pub const INTENT_TRAILER: [&str; 4] = ["confidence", "best", "alpha", "stamp"];

/// The posterior as `Float64MultiArray`, one dimension of n + 4 values:
/// `[P(G_0) … P(G_{n−1}), confidence, best, alpha, stamp]` where `best` is the goal's index
/// in the goal array (−1 for none), `alpha` the blend weight of the command answering the
/// same pose, and `stamp` that pose's `header.stamp` in seconds, so a plot can pair the row
/// with the command and the markers. The dimension's label spells the layout out.
pub fn intent_array(i: &Intent, alpha: f64, stamp: Time) -> Float64MultiArray {
    let n = (i.count as usize).min(MAX_GOALS);
    let mut data = Vec::with_capacity(n + INTENT_TRAILER.len());
    data.extend_from_slice(&i.probabilities[..n]);
    let best = if i.best == NONE || i.best as usize >= n {
        -1.0
    } else {
        i.best as f64
    };
    data.extend_from_slice(&[i.confidence, best, alpha, time::seconds(stamp)]);
    Float64MultiArray {
        layout: MultiArrayLayout {
            dim: vec![MultiArrayDimension {
                label: format!("p[{n}],confidence,best,alpha,stamp"),
                size: data.len() as u32,
                stride: data.len() as u32,
            }],
            data_offset: 0,
        },
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::super::msgs::{Marker, Pose, Quaternion};
    use super::*;

    const NOW: i64 = 1_765_000_000_000_000_000;

    fn at(limits: &Limits) -> Arrival<'_> {
        Arrival {
            topic: "/shared_intent/hand_pose",
            frame_id: "world",
            now_ros_ns: NOW,
            limits,
        }
    }

    fn pose(frame: &str, stamp_ns: i64, x: f64) -> PoseStamped {
        PoseStamped {
            header: Header {
                stamp: time::from_ns(stamp_ns),
                frame_id: frame.into(),
            },
            pose: Pose {
                position: Vector3 { x, y: 0.1, z: 0.2 },
                orientation: Quaternion::default(),
            },
        }
    }

    #[test]
    fn a_good_pose_converts_with_the_offset() {
        let l = Limits::default();
        let off = NOW - 5_000_000_000;
        let h = hand_pose(&pose("world", NOW - 1000, 0.5), &at(&l), off).unwrap();
        assert_eq!(h.stamp_ns, 5_000_000_000 - 1000);
        assert_eq!(h.position, [0.5, 0.1, 0.2]);
        assert_eq!(h.orientation, [0.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn bad_poses_are_refused_naming_topic_and_field() {
        let l = Limits::default();
        let a = at(&l);
        let kind = |m: PoseStamped| hand_pose(&m, &a, 0).unwrap_err();
        let r = kind(pose("map", NOW, 0.0));
        assert_eq!(r.kind, IssueKind::Other);
        assert!(r.detail.contains("frame_id \"map\""), "{}", r.detail);
        let r = kind(pose("world", NOW, f64::NAN));
        assert_eq!(r.kind, IssueKind::NotFinite);
        assert!(r.detail.contains("/shared_intent/hand_pose: pose.position"));
        assert_eq!(
            kind(pose("world", NOW - 3_000_000_000, 0.0)).kind,
            IssueKind::StampPast
        );
        assert_eq!(
            kind(pose("world", NOW + 3_000_000_000, 0.0)).kind,
            IssueKind::StampFuture
        );
        assert_eq!(kind(pose("world", 0, 0.0)).kind, IssueKind::StampZero);
        let mut m = pose("world", NOW, 0.0);
        m.header.stamp.nanosec = 2_000_000_000;
        assert!(kind(m).detail.contains("nanosec"));
        let mut m = pose("world", NOW, 0.0);
        m.pose.orientation.w = f64::INFINITY;
        assert_eq!(kind(m).kind, IssueKind::NotFinite);
    }

    fn goals(n: usize) -> PoseArray {
        PoseArray {
            header: Header {
                stamp: time::from_ns(NOW - 600_000_000_000),
                frame_id: "world".into(),
            },
            poses: (0..n)
                .map(|i| Pose {
                    position: Vector3 {
                        x: i as f64,
                        y: 0.0,
                        z: 0.0,
                    },
                    ..Pose::default()
                })
                .collect(),
        }
    }

    #[test]
    fn goal_arrays_keep_order_and_ids_and_refuse_too_many() {
        let l = Limits::default();
        let a = at(&l);
        let s = goal_set(&goals(3), &a, &[], 7).unwrap();
        assert_eq!((s.version, s.count, &s.ids[..3]), (7, 3, &[0, 1, 2][..]));
        assert_eq!(s.positions[2], [2.0, 0.0, 0.0]);
        let s = goal_set(&goals(2), &a, &[10, 20], 1).unwrap();
        assert_eq!(&s.ids[..2], &[10, 20]);
        let r = goal_set(&goals(MAX_GOALS + 1), &a, &[], 1).unwrap_err();
        assert_eq!(r.kind, IssueKind::GoalCount);
        assert!(
            r.detail.contains(&format!(
                "{} poses exceed MAX_GOALS = {MAX_GOALS}",
                MAX_GOALS + 1
            )),
            "{}",
            r.detail
        );
        let mut g = goals(2);
        g.poses[1].position.y = f64::NAN;
        assert!(goal_set(&g, &a, &[], 1)
            .unwrap_err()
            .detail
            .contains("poses[1]"));
        g = goals(1);
        g.header.frame_id = "odom".into();
        assert_eq!(goal_set(&g, &a, &[], 1).unwrap_err().kind, IssueKind::Other);
        assert_eq!(
            goal_set(&goals(3), &a, &[1], 1).unwrap_err().kind,
            IssueKind::GoalCount
        );
    }

    fn sphere(ns: &str, id: i32, x: f64, diameter: f64) -> Marker {
        Marker {
            header: Header {
                stamp: Time::default(),
                frame_id: "world".into(),
            },
            ns: ns.into(),
            id,
            type_: marker_type::SPHERE,
            action: marker_action::ADD,
            pose: Pose {
                position: Vector3 { x, y: 0.1, z: 0.0 },
                ..Pose::default()
            },
            scale: Vector3 {
                x: diameter,
                y: diameter,
                z: diameter,
            },
            ..Marker::default()
        }
    }

    fn markers(list: Vec<Marker>) -> MarkerArray {
        MarkerArray { markers: list }
    }

    #[test]
    fn sphere_markers_become_the_obstacle_set_in_rviz_order() {
        let l = Limits::default();
        let a = at(&l);
        let s = obstacle_set(
            &markers(vec![sphere("a", 1, 0.2, 0.1), sphere("a", 2, -0.2, 0.06)]),
            &a,
            4,
        )
        .unwrap();
        assert_eq!((s.version, s.count), (4, 2));
        assert_eq!(s.centers[0], [0.2, 0.1, 0.0]);
        assert!((s.radii[0] - 0.05).abs() < 1e-15 && (s.radii[1] - 0.03).abs() < 1e-15);
        // The same (ns, id) again moves it; a DELETE takes it out; DELETEALL clears before it.
        let mut del = sphere("a", 1, 0.0, 0.1);
        del.action = marker_action::DELETE;
        let mut clear = sphere("", 0, 0.0, 0.0);
        clear.action = marker_action::DELETEALL;
        let list = vec![
            sphere("a", 1, 0.2, 0.1),
            sphere("b", 1, 0.3, 0.1),
            sphere("a", 1, 0.25, 0.1),
            del,
        ];
        let s = obstacle_set(&markers(list), &a, 1).unwrap();
        assert_eq!((s.count, s.centers[0]), (1, [0.3, 0.1, 0.0]));
        let s = obstacle_set(
            &markers(vec![sphere("a", 1, 0.2, 0.1), clear.clone()]),
            &a,
            1,
        );
        assert_eq!(s.unwrap().count, 0);
        assert_eq!(obstacle_set(&markers(vec![clear]), &a, 1).unwrap().count, 0);
    }

    #[test]
    fn anything_but_spheres_refuses_the_whole_array_naming_the_marker() {
        let l = Limits::default();
        let a = at(&l);
        let refused = |k: Marker| {
            obstacle_set(&markers(vec![sphere("a", 1, 0.2, 0.1), k]), &a, 1)
                .unwrap_err()
                .detail
        };
        let mut cube = sphere("a", 2, 0.0, 0.1);
        cube.type_ = 1;
        assert!(refused(cube).contains("markers[1].type = 1 is not SPHERE"));
        let mut stretched = sphere("a", 2, 0.0, 0.1);
        stretched.scale.z = 0.2;
        assert!(refused(stretched).contains("markers[1].scale = (0.1, 0.1, 0.2)"));
        assert!(refused(sphere("a", 2, 0.0, 0.0)).contains("markers[1].scale"));
        let mut nan = sphere("a", 2, 0.0, 0.1);
        nan.pose.position.y = f64::NAN;
        assert!(refused(nan).contains("markers[1].pose.position holds NaN"));
        let mut odom = sphere("a", 2, 0.0, 0.1);
        odom.header.frame_id = "odom".into();
        let d = refused(odom);
        assert!(
            d.contains("\"odom\"") && d.contains("markers[1].header"),
            "{d}"
        );
        let mut arrow = sphere("a", 2, 0.0, 0.1);
        arrow.action = 7;
        assert!(refused(arrow).contains("markers[1].action = 7"));
        let many: Vec<Marker> = (0..=MAX_OBSTACLES as i32)
            .map(|i| sphere("a", i, 0.0, 0.1))
            .collect();
        let r = obstacle_set(&markers(many), &a, 1).unwrap_err();
        assert!(r.detail.contains("exceed MAX_OBSTACLES"), "{}", r.detail);
    }

    fn twist(stamp_ns: i64, vx: f64) -> TwistStamped {
        TwistStamped {
            header: Header {
                stamp: time::from_ns(stamp_ns),
                frame_id: "world".into(),
            },
            twist: Twist {
                linear: Vector3 {
                    x: vx,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3::default(),
            },
        }
    }

    #[test]
    fn the_virtual_hand_integrates_clamps_and_resets() {
        let l = Limits::default();
        let a = at(&l);
        let mut h = VirtualHand::new([-1.0; 3], [1.0; 3], [0.0; 3], 1.0);
        h.step(&twist(NOW - 20_000_000, 1.0), &a, 0).unwrap();
        assert_eq!(h.position(), [0.0; 3]);
        // 10 ms at 1 m/s.
        h.step(&twist(NOW - 10_000_000, 1.0), &a, 0).unwrap();
        assert!((h.position()[0] - 0.01).abs() < 1e-12);
        // A long gap integrates at most 100 ms, and the box holds.
        let mut far = VirtualHand::new([-1.0; 3], [0.05, 1.0, 1.0], [0.0; 3], 5.0);
        far.step(&twist(NOW - 900_000_000, 1.0), &a, 0).unwrap();
        far.step(&twist(NOW, 1.0), &a, 0).unwrap();
        assert_eq!(far.position()[0], 0.05);
        // Silence past the reset returns home.
        let mut r = VirtualHand::new([-1.0; 3], [1.0; 3], [0.0, 0.0, 0.3], 0.5);
        r.step(&twist(NOW - 1_900_000_000, 1.0), &a, 0).unwrap();
        r.step(&twist(NOW - 1_850_000_000, 1.0), &a, 0).unwrap();
        assert!(r.position()[0] > 0.0);
        r.step(&twist(NOW, 1.0), &a, 0).unwrap();
        assert_eq!(r.position(), [0.0, 0.0, 0.3]);
        assert_eq!(
            h.step(&twist(NOW, f64::NAN), &a, 0).unwrap_err().kind,
            IssueKind::NotFinite
        );
    }

    #[test]
    fn commands_echo_the_stamp_and_intents_follow_the_layout() {
        let c = Command {
            velocity: [0.1, -0.2, 0.3],
            ..Command::default()
        };
        let stamp = Time {
            sec: 12,
            nanosec: 34,
        };
        let t = command_twist(&c, stamp, "world");
        assert_eq!(t.header.stamp, stamp);
        assert_eq!(t.twist.linear.to_array(), [0.1, -0.2, 0.3]);
        assert_eq!(t.twist.angular.to_array(), [0.0; 3]);
        assert_eq!(stop_twist(stamp, "world").twist.linear.to_array(), [0.0; 3]);
        let mut i = Intent {
            count: 2,
            best: 1,
            confidence: 0.4,
            ..Intent::default()
        };
        i.probabilities[..2].copy_from_slice(&[0.3, 0.7]);
        let a = intent_array(&i, 0.25, stamp);
        assert_eq!(a.data, vec![0.3, 0.7, 0.4, 1.0, 0.25, 12.000000034]);
        assert_eq!(a.layout.dim[0].size, 6);
        i.best = NONE;
        assert_eq!(intent_array(&i, 0.0, stamp).data[3], -1.0);
    }
}
