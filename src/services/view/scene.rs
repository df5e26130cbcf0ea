//! The 3-D picture of one frame as a Foxglove `SceneUpdate`, built from plain values so a
//! unit test reaches it without a server or a pipeline.
//!
//! Every entity is in the frame [`WORLD`] (the pipeline's metres, the frame the ROS 2 bridge
//! calls `world` by default). The entities, by id:
//! - `goal/<id>`: one sphere per goal of the current goal set; its diameter grows linearly
//!   with the goal's probability from [`GOAL_MIN_DIAMETER`] to [`GOAL_MAX_DIAMETER`] and its
//!   colour goes from grey (0) to green (1), so the believed goal is the biggest and
//!   greenest at a glance; metadata `goal_id`, `probability`, `best`;
//! - `obstacle/<i>`: one translucent red sphere per obstacle, its true radius (each stage
//!   adds its own margin); metadata `radius`;
//! - `hand`: the operator's hand (blue sphere); `hand_path`: its recent path (blue line);
//! - `robot`: the end effector (orange cube); `robot_path`: its recent path (orange line);
//! - `command`: three arrows from the end effector, each the velocity times
//!   [`ARROW_SECONDS`] (where it would take the arm in that time): u* = `Command::velocity`
//!   (white), u = `Command::user_velocity` (blue), p_T = `Command::planned_velocity` (green);
//! - `arm`: the arm's links where the arm exists (`joint_state` is published): a grey line
//!   through the points of the arm's skeleton, in order the base, the origins of the seven
//!   joint frames, the flange and the end-effector point (the last at the robot), with a
//!   sphere at each; computed by forward kinematics of `shared_intent_core::arm::PANDA` in
//!   the arm's base frame and placed into [`WORLD`] as `actuate` places its arm.

use foxglove::schemas::{
    ArrowPrimitive, Color, CubePrimitive, KeyValuePair, LinePrimitive, Point3, Pose, Quaternion,
    SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
};

/// The frame id of every entity.
pub const WORLD: &str = "world";
/// A goal's diameter at probability 0 and 1, m.
pub const GOAL_MIN_DIAMETER: f64 = 0.02;
pub const GOAL_MAX_DIAMETER: f64 = 0.10;
/// An arrow is a velocity times this, s.
pub const ARROW_SECONDS: f64 = 0.5;
/// Velocities below this draw no arrow (a zero-length arrow has no direction), m/s.
const MIN_SPEED: f64 = 1e-6;

/// One goal as drawn: its id, position and probability (`None` when the latest intent is
/// not about this goal set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalView {
    pub id: u32,
    pub position: [f64; 3],
    pub probability: Option<f64>,
    pub best: bool,
}

/// The three velocities of the latest command, m/s.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Arrows {
    pub blended: [f64; 3],
    pub user: [f64; 3],
    pub planned: [f64; 3],
}

/// What one frame shows.
#[derive(Debug, Clone, Default)]
pub struct SceneInput<'a> {
    /// Wall-clock time of the frame (what Foxglove shows on its time line), ns since the epoch.
    pub time_ns: u64,
    pub goals: &'a [GoalView],
    pub hand: Option<[f64; 3]>,
    pub hand_path: &'a [[f64; 3]],
    pub robot: Option<[f64; 3]>,
    pub robot_path: &'a [[f64; 3]],
    pub arrows: Option<Arrows>,
    /// `seq` of the intent the probabilities come from, in the goals' metadata so a client
    /// can pair a frame with the intent channel's message of the same frame.
    pub intent_seq: Option<u64>,
    /// The arm's skeleton, pipeline frame (see the module's doc), when there is an arm.
    pub arm: Option<&'a [[f64; 3]]>,
    /// The obstacles, (centre, radius).
    pub obstacles: &'a [([f64; 3], f64)],
}

/// An obstacle's colour: red, translucent so the paths behind it show.
pub const OBSTACLE_COLOR: Color = Color {
    r: 0.9,
    g: 0.15,
    b: 0.1,
    a: 0.45,
};

/// A goal's diameter for probability `p` (clamped to [0, 1]; unknown draws the smallest).
pub fn goal_diameter(p: Option<f64>) -> f64 {
    let p = p.unwrap_or(0.0).clamp(0.0, 1.0);
    GOAL_MIN_DIAMETER + (GOAL_MAX_DIAMETER - GOAL_MIN_DIAMETER) * p
}

/// A goal's colour for probability `p`: grey to green, more opaque when more probable.
pub fn goal_color(p: Option<f64>) -> Color {
    let p = p.unwrap_or(0.0).clamp(0.0, 1.0);
    Color {
        r: 0.6 * (1.0 - p),
        g: 0.6 + 0.4 * p,
        b: 0.6 * (1.0 - p),
        a: 0.35 + 0.65 * p,
    }
}

fn timestamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

fn v3(p: [f64; 3]) -> Vector3 {
    Vector3 {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

const IDENTITY: Quaternion = Quaternion {
    x: 0.0,
    y: 0.0,
    z: 0.0,
    w: 1.0,
};

fn pose(at: [f64; 3], orientation: Quaternion) -> Option<Pose> {
    Some(Pose {
        position: Some(v3(at)),
        orientation: Some(orientation),
    })
}

/// The rotation taking +x (the direction an `ArrowPrimitive` points) onto the unit vector
/// `d`: the half-way quaternion; for `d` = −x, half a turn about z.
pub fn rotation_from_x(d: [f64; 3]) -> Quaternion {
    let dot = d[0];
    if dot < -1.0 + 1e-9 {
        return Quaternion {
            x: 0.0,
            y: 0.0,
            z: 1.0,
            w: 0.0,
        };
    }
    // q = (x × d, 1 + x·d), normalised; x × d = (0, −d_z, d_y).
    let (x, y, z, w) = (0.0, -d[2], d[1], 1.0 + dot);
    let n = (x * x + y * y + z * z + w * w).sqrt();
    Quaternion {
        x: x / n,
        y: y / n,
        z: z / n,
        w: w / n,
    }
}

/// An arrow from `from` along `velocity` × [`ARROW_SECONDS`]; `None` for a standing still.
pub fn arrow(from: [f64; 3], velocity: [f64; 3], color: Color) -> Option<ArrowPrimitive> {
    let speed = velocity.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !speed.is_finite() || speed < MIN_SPEED {
        return None;
    }
    let dir = velocity.map(|c| c / speed);
    let length = speed * ARROW_SECONDS;
    Some(ArrowPrimitive {
        pose: pose(from, rotation_from_x(dir)),
        shaft_length: 0.75 * length,
        shaft_diameter: 0.006,
        head_length: 0.25 * length,
        head_diameter: 0.016,
        color: Some(color),
    })
}

fn meta(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value,
    }
}

fn entity(id: String, time: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(time),
        frame_id: WORLD.into(),
        id,
        // Each frame replaces the last: no lifetime, the next update overwrites by id.
        lifetime: None,
        frame_locked: false,
        ..SceneEntity::default()
    }
}

fn path(points: &[[f64; 3]], color: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: foxglove::schemas::line_primitive::Type::LineStrip as i32,
        pose: pose([0.0; 3], IDENTITY),
        thickness: 0.004,
        scale_invariant: false,
        points: points
            .iter()
            .map(|p| Point3 {
                x: p[0],
                y: p[1],
                z: p[2],
            })
            .collect(),
        color: Some(color),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// The frame's scene. Goals that left the goal set are deleted by the caller's choice of
/// [`deletions_for`]; everything else is replaced by id.
pub fn build(input: &SceneInput<'_>) -> SceneUpdate {
    let time = timestamp(input.time_ns);
    let mut entities = Vec::with_capacity(input.goals.len() + input.obstacles.len() + 5);
    for (i, &(c, r)) in input.obstacles.iter().enumerate() {
        let mut e = entity(format!("obstacle/{i}"), time);
        e.spheres.push(SpherePrimitive {
            pose: pose(c, IDENTITY),
            size: Some(v3([2.0 * r; 3])),
            color: Some(OBSTACLE_COLOR),
        });
        e.metadata.push(meta("radius", format!("{r:.4}")));
        entities.push(e);
    }
    for g in input.goals {
        let mut e = entity(format!("goal/{}", g.id), time);
        let d = goal_diameter(g.probability);
        e.spheres.push(SpherePrimitive {
            pose: pose(g.position, IDENTITY),
            size: Some(v3([d; 3])),
            color: Some(goal_color(g.probability)),
        });
        e.metadata.push(meta("goal_id", g.id.to_string()));
        e.metadata.push(meta(
            "probability",
            g.probability
                .map_or("unknown".into(), |p| format!("{p:.4}")),
        ));
        e.metadata.push(meta("best", g.best.to_string()));
        if let Some(seq) = input.intent_seq {
            e.metadata.push(meta("intent_seq", seq.to_string()));
        }
        entities.push(e);
    }
    let blue = Color {
        r: 0.2,
        g: 0.45,
        b: 1.0,
        a: 1.0,
    };
    let orange = Color {
        r: 1.0,
        g: 0.55,
        b: 0.1,
        a: 1.0,
    };
    if let Some(h) = input.hand {
        let mut e = entity("hand".into(), time);
        e.spheres.push(SpherePrimitive {
            pose: pose(h, IDENTITY),
            size: Some(v3([0.03; 3])),
            color: Some(blue),
        });
        entities.push(e);
    }
    if input.hand_path.len() >= 2 {
        let mut e = entity("hand_path".into(), time);
        e.lines
            .push(path(input.hand_path, Color { a: 0.6, ..blue }));
        entities.push(e);
    }
    if let Some(r) = input.robot {
        let mut e = entity("robot".into(), time);
        e.cubes.push(CubePrimitive {
            pose: pose(r, IDENTITY),
            size: Some(v3([0.035; 3])),
            color: Some(orange),
        });
        entities.push(e);
        if let Some(a) = input.arrows {
            let mut e = entity("command".into(), time);
            e.arrows.extend(
                [
                    arrow(
                        r,
                        a.blended,
                        Color {
                            r: 1.0,
                            g: 1.0,
                            b: 1.0,
                            a: 1.0,
                        },
                    ),
                    arrow(r, a.user, blue),
                    arrow(
                        r,
                        a.planned,
                        Color {
                            r: 0.1,
                            g: 0.85,
                            b: 0.3,
                            a: 1.0,
                        },
                    ),
                ]
                .into_iter()
                .flatten(),
            );
            e.metadata.push(meta("u_star", "white".into()));
            e.metadata.push(meta("u", "blue".into()));
            e.metadata.push(meta("p_T", "green".into()));
            entities.push(e);
        }
    }
    if let Some(points) = input.arm.filter(|p| p.len() >= 2) {
        let grey = Color {
            r: 0.75,
            g: 0.75,
            b: 0.78,
            a: 0.9,
        };
        let mut e = entity("arm".into(), time);
        let mut line = path(points, grey);
        line.thickness = 0.02;
        e.lines.push(line);
        e.spheres.extend(points.iter().map(|&p| SpherePrimitive {
            pose: pose(p, IDENTITY),
            size: Some(v3([0.035; 3])),
            color: Some(grey),
        }));
        e.metadata.push(meta(
            "points",
            "base, joints 1-7, flange, end effector".into(),
        ));
        entities.push(e);
    }
    if input.robot_path.len() >= 2 {
        let mut e = entity("robot_path".into(), time);
        e.lines
            .push(path(input.robot_path, Color { a: 0.6, ..orange }));
        entities.push(e);
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Deletions for entities a frame no longer draws (goals of an old goal set, an arrow set
/// with no command), by id.
pub fn deletions_for(ids: impl IntoIterator<Item = String>, time_ns: u64) -> SceneUpdate {
    use foxglove::schemas::{scene_entity_deletion::Type, SceneEntityDeletion};
    SceneUpdate {
        deletions: ids
            .into_iter()
            .map(|id| SceneEntityDeletion {
                timestamp: Some(timestamp(time_ns)),
                r#type: Type::MatchingId as i32,
                id,
            })
            .collect(),
        entities: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn goals(ps: &[f64]) -> Vec<GoalView> {
        ps.iter()
            .enumerate()
            .map(|(i, &p)| GoalView {
                id: 10 + i as u32,
                position: [i as f64, 0.0, 0.0],
                probability: Some(p),
                best: false,
            })
            .collect()
    }

    #[test]
    fn the_most_probable_goal_is_the_biggest_and_greenest() {
        let g = goals(&[0.1, 0.7, 0.2]);
        let s = build(&SceneInput {
            goals: &g,
            ..SceneInput::default()
        });
        let sizes: Vec<f64> = s.entities[..3]
            .iter()
            .map(|e| e.spheres[0].size.unwrap().x)
            .collect();
        let greens: Vec<f64> = s.entities[..3]
            .iter()
            .map(|e| e.spheres[0].color.unwrap().g)
            .collect();
        assert!(sizes[1] > sizes[0] && sizes[1] > sizes[2], "{sizes:?}");
        assert!(greens[1] > greens[0] && greens[1] > greens[2], "{greens:?}");
        assert_eq!(s.entities[1].id, "goal/11");
        assert_eq!(goal_diameter(Some(1.0)), GOAL_MAX_DIAMETER);
        assert_eq!(goal_diameter(None), GOAL_MIN_DIAMETER);
        assert_eq!(goal_diameter(Some(f64::NAN).filter(|p| !p.is_nan())), 0.02);
    }

    fn rotate(q: Quaternion, v: [f64; 3]) -> [f64; 3] {
        // v' = v + 2w (u × v) + 2 u × (u × v), u = (x, y, z).
        let u = [q.x, q.y, q.z];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let t = cross(u, v);
        let t2 = cross(u, t);
        [0, 1, 2].map(|i| v[i] + 2.0 * q.w * t[i] + 2.0 * t2[i])
    }

    #[test]
    fn arrows_point_along_their_velocity() {
        for v in [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.0, 0.0, -2.0],
            [-3.0, 0.0, 0.0],
            [0.3, -0.4, 0.5],
        ] {
            let a = arrow([0.0; 3], v, Color::default()).unwrap();
            let speed = v.iter().map(|c| c * c).sum::<f64>().sqrt();
            let d = rotate(a.pose.unwrap().orientation.unwrap(), [1.0, 0.0, 0.0]);
            for i in 0..3 {
                assert!((d[i] - v[i] / speed).abs() < 1e-9, "{v:?} → {d:?}");
            }
            let len = a.shaft_length + a.head_length;
            assert!((len - speed * ARROW_SECONDS).abs() < 1e-12);
        }
        assert!(arrow([0.0; 3], [0.0; 3], Color::default()).is_none());
        assert!(arrow([0.0; 3], [f64::NAN, 0.0, 0.0], Color::default()).is_none());
    }

    #[test]
    fn command_arrows_need_a_robot_and_paths_two_points() {
        let arrows = Arrows {
            blended: [0.1, 0.0, 0.0],
            user: [0.0, 0.1, 0.0],
            planned: [0.0; 3],
        };
        let s = build(&SceneInput {
            arrows: Some(arrows),
            hand_path: &[[0.0; 3]],
            ..SceneInput::default()
        });
        assert!(s.entities.is_empty());
        let s = build(&SceneInput {
            robot: Some([0.0; 3]),
            arrows: Some(arrows),
            robot_path: &[[0.0; 3], [0.1, 0.0, 0.0]],
            ..SceneInput::default()
        });
        let ids: Vec<&str> = s.entities.iter().map(|e| e.id.as_str()).collect();
        assert_eq!(ids, ["robot", "command", "robot_path"]);
        // p_T is zero: two arrows.
        assert_eq!(s.entities[1].arrows.len(), 2);
        assert!(s.entities.iter().all(|e| e.frame_id == WORLD));
    }

    #[test]
    fn the_arm_is_a_line_through_its_points() {
        let pts = [[0.0; 3], [0.0, 0.0, 0.3], [0.2, 0.0, 0.5]];
        let s = build(&SceneInput {
            arm: Some(&pts),
            ..SceneInput::default()
        });
        assert_eq!(s.entities.len(), 1);
        let e = &s.entities[0];
        assert_eq!(e.id, "arm");
        assert_eq!(e.lines[0].points.len(), 3);
        assert_eq!(e.lines[0].points[2].x, 0.2);
        assert_eq!(e.spheres.len(), 3);
        let one = build(&SceneInput {
            arm: Some(&pts[..1]),
            ..SceneInput::default()
        });
        assert!(one.entities.is_empty());
    }

    #[test]
    fn an_obstacle_is_a_translucent_sphere_of_its_diameter() {
        let o = [([0.1, 0.2, 0.3], 0.04)];
        let s = build(&SceneInput {
            obstacles: &o,
            ..SceneInput::default()
        });
        let e = s
            .entities
            .iter()
            .find(|e| e.id == "obstacle/0")
            .expect("the obstacle");
        let sphere = &e.spheres[0];
        let size = sphere.size.expect("a size");
        assert_eq!((size.x, size.y, size.z), (0.08, 0.08, 0.08));
        let at = sphere.pose.and_then(|p| p.position).expect("a position");
        assert_eq!((at.x, at.y, at.z), (0.1, 0.2, 0.3));
        assert!(sphere.color.is_some_and(|c| c.a < 1.0 && c.r > c.g));
        let radius = e.metadata.iter().find(|m| m.key == "radius");
        assert_eq!(radius.map(|m| m.value.as_str()), Some("0.0400"));
    }
}
