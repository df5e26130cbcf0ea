//! The belief as RViz/Foxglove markers (`visualization_msgs/MarkerArray`, Jazzy layout):
//! each goal a sphere whose size and colour grow with its probability, the hand a small
//! sphere, u* and p_T arrows from the hand. Pure: built from the last goal set, intent and
//! command.
//!
//! Arrows show a velocity as the displacement it makes in [`ARROW_SECONDS`], so 0.2 m/s
//! draws a 10 cm arrow; markers carry a lifetime so a stopped bridge's markers vanish.

use ipc_types::{Command, GoalSet, Intent, ObstacleSet};

use super::msgs::{
    marker_action, marker_type, ColorRGBA, Header, Marker, MarkerArray, Pose, Time, Vector3,
};

/// A velocity's arrow is the displacement it makes in this long, s.
pub const ARROW_SECONDS: f64 = 0.5;
/// Goal sphere diameter at probability 0 and 1, m.
pub const GOAL_MIN_M: f64 = 0.03;
pub const GOAL_MAX_M: f64 = 0.12;
/// How long a marker stays without an update, s.
const LIFETIME_S: i32 = 1;

fn marker(header: &Header, ns: &str, id: i32, kind: i32, color: ColorRGBA) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.into(),
        id,
        type_: kind,
        action: 0,
        color,
        lifetime: Time {
            sec: LIFETIME_S,
            nanosec: 0,
        },
        ..Marker::default()
    }
}

fn sphere(header: &Header, ns: &str, id: i32, at: [f64; 3], d: f64, color: ColorRGBA) -> Marker {
    Marker {
        pose: Pose {
            position: Vector3::from_array(at),
            ..Pose::default()
        },
        scale: Vector3 { x: d, y: d, z: d },
        ..marker(header, ns, id, marker_type::SPHERE, color)
    }
}

fn arrow(header: &Header, ns: &str, from: [f64; 3], v: [f64; 3], color: ColorRGBA) -> Marker {
    let to = [
        from[0] + v[0] * ARROW_SECONDS,
        from[1] + v[1] * ARROW_SECONDS,
        from[2] + v[2] * ARROW_SECONDS,
    ];
    Marker {
        // Arrow from points: shaft diameter, head diameter, head length.
        scale: Vector3 {
            x: 0.01,
            y: 0.02,
            z: 0.02,
        },
        points: vec![Vector3::from_array(from), Vector3::from_array(to)],
        ..marker(header, ns, 0, marker_type::ARROW, color)
    }
}

/// The obstacle set as the bridge takes it in ([`crate::convert::obstacle_set`]): a
/// DELETEALL, then one SPHERE per obstacle (namespace `obstacles`, id its index, diameter
/// twice its radius), so reading it back gives the same set, and a viewer replaces the old
/// set rather than adding to it. No lifetime: an obstacle stays until the next set.
pub fn obstacles(header: &Header, set: &ObstacleSet) -> MarkerArray {
    let red = ColorRGBA {
        r: 0.9,
        g: 0.2,
        b: 0.1,
        a: 0.6,
    };
    let clear = Marker {
        header: header.clone(),
        action: marker_action::DELETEALL,
        ..Marker::default()
    };
    let spheres = set.spheres().enumerate().map(|(i, (c, r))| Marker {
        lifetime: Time::default(),
        ..sphere(header, "obstacles", i as i32, c, 2.0 * r, red)
    });
    MarkerArray {
        markers: std::iter::once(clear).chain(spheres).collect(),
    }
}

/// Grey at probability 0 to green at 1, more opaque as it grows.
pub fn goal_color(p: f64) -> ColorRGBA {
    let p = p.clamp(0.0, 1.0) as f32;
    ColorRGBA {
        r: 0.6 * (1.0 - p),
        g: 0.6 + 0.4 * p,
        b: 0.6 * (1.0 - p),
        a: 0.4 + 0.6 * p,
    }
}

/// Sphere diameter of a goal at probability `p`, m.
pub fn goal_size(p: f64) -> f64 {
    GOAL_MIN_M + (GOAL_MAX_M - GOAL_MIN_M) * p.clamp(0.0, 1.0)
}

/// The markers for one answered pose: goals (ns `goals`, id = index in the goal array),
/// hand (`hand`), u* (`command`, blue) and p_T (`plan`, orange).
pub fn belief(
    header: &Header,
    goals: &GoalSet,
    intent: Option<&Intent>,
    command: &Command,
    hand: [f64; 3],
) -> MarkerArray {
    let mut markers = Vec::with_capacity(goals.valid_positions().len() + 3);
    // Probabilities only from an intent on this very goal set.
    let probs = intent.filter(|i| i.goal_set_version == goals.version && i.count == goals.count);
    for (k, g) in goals.valid_positions().iter().enumerate() {
        let p = probs.map_or(0.0, |i| i.probabilities[k]);
        markers.push(sphere(
            header,
            "goals",
            k as i32,
            *g,
            goal_size(p),
            goal_color(p),
        ));
    }
    let blue = ColorRGBA {
        r: 0.1,
        g: 0.3,
        b: 1.0,
        a: 1.0,
    };
    markers.push(sphere(header, "hand", 0, hand, 0.04, blue));
    markers.push(arrow(header, "command", hand, command.velocity, blue));
    let orange = ColorRGBA {
        r: 1.0,
        g: 0.55,
        b: 0.0,
        a: 1.0,
    };
    markers.push(arrow(
        header,
        "plan",
        hand,
        command.planned_velocity,
        orange,
    ));
    MarkerArray { markers }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::convert::{obstacle_set, Arrival};

    #[test]
    fn an_obstacle_set_drawn_as_markers_reads_back_as_the_same_set() {
        let set =
            ObstacleSet::from_spheres(7, &[([0.1, -0.2, 0.3], 0.04), ([-0.3, 0.0, 0.1], 0.1)])
                .unwrap();
        let header = Header {
            stamp: Time { sec: 5, nanosec: 0 },
            frame_id: "world".into(),
        };
        let m = obstacles(&header, &set);
        assert_eq!(m.markers.len(), 3, "a DELETEALL and the two spheres");
        assert_eq!(m.markers[0].action, marker_action::DELETEALL);
        let limits = ipc_types::Limits::default();
        let at = Arrival {
            topic: "/shared_intent/obstacles",
            frame_id: "world",
            now_ros_ns: 5_000_000_000,
            limits: &limits,
        };
        let back = obstacle_set(&m, &at, 7).unwrap();
        assert_eq!(back, set);
        // An empty set clears what a viewer shows.
        let none = obstacles(&header, &ObstacleSet::from_spheres(8, &[]).unwrap());
        assert_eq!(obstacle_set(&none, &at, 8).unwrap().count, 0);
    }

    #[test]
    fn the_likeliest_goal_is_the_biggest_and_greenest_sphere() {
        let goals =
            GoalSet::from_positions(3, &[[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]).unwrap();
        let mut i = Intent {
            goal_set_version: 3,
            count: 3,
            best: 2,
            ..Intent::default()
        };
        i.probabilities[..3].copy_from_slice(&[0.1, 0.2, 0.7]);
        let c = Command {
            velocity: [0.2, 0.0, 0.0],
            ..Command::default()
        };
        let m = belief(&Header::default(), &goals, Some(&i), &c, [0.5, 0.5, 0.5]);
        let spheres: Vec<&Marker> = m.markers.iter().filter(|m| m.ns == "goals").collect();
        assert_eq!(spheres.len(), 3);
        let biggest = spheres
            .iter()
            .max_by(|a, b| a.scale.x.total_cmp(&b.scale.x))
            .unwrap();
        assert_eq!(biggest.id, 2);
        assert_eq!(biggest.pose.position.to_array(), [0.0, 1.0, 0.0]);
        assert!(biggest.color.g > spheres[0].color.g);
        let cmd = m.markers.iter().find(|m| m.ns == "command").unwrap();
        assert_eq!(cmd.points[1].to_array(), [0.6, 0.5, 0.5]);
        // An intent on another goal set colours nothing.
        i.goal_set_version = 2;
        let m = belief(&Header::default(), &goals, Some(&i), &c, [0.0; 3]);
        assert!(m
            .markers
            .iter()
            .filter(|m| m.ns == "goals")
            .all(|m| m.scale.x == GOAL_MIN_M));
    }
}
