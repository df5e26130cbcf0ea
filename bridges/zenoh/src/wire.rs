//! The contract's messages as bytes on a network: the little-endian C layout of docs/interfaces.md's
//! "Message layouts" table, field by field, so a peer in any language decodes them from that
//! table alone (and this side decodes theirs), whatever the byte order of either host.
//!
//! Written out field by field rather than by reinterpreting the `#[repr(C)]` struct's memory:
//! the shared-memory contract is "little-endian as the machine is", a network one must not
//! depend on the machine; and a foreign payload of the wrong length is refused by name
//! instead of being read past its end.

use ipc_types::{
    Command, GoalSet, HandPose, Intent, JointState, ObstacleSet, RobotState, Topic, MAX_GOALS,
    MAX_OBSTACLES,
};

use shared_intent_runtime::message::{type_name, Msg};

/// A payload that is not the message its topic carries.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum WireError {
    #[error("{message}: payload of {found} bytes, the layout has {expected}{}", old_layout_hint(*found, *expected))]
    Length {
        message: &'static str,
        found: usize,
        expected: usize,
    },
}

/// The goal set's size for a capacity of `goals`: version, count, pad, then ids and positions.
const fn goal_set_size(goals: usize) -> usize {
    16 + 28 * goals
}

/// The intent's size for a capacity of `goals`: the fixed fields (seq, stamp_ns, sent_ns,
/// goal_set_version, count, best, confidence; planned_velocity, method, flags, model_version,
/// model_approaches) and one probability a goal.
const fn intent_size(goals: usize) -> usize {
    88 + 8 * goals
}

/// The intent before `model_version` and `model_approaches` were appended (type name
/// `shared_intent::Intent[128]`): 8 bytes shorter.
const INTENT_SIZE_BEFORE_MODEL_FIELDS: usize = intent_size(MAX_GOALS) - 8;

/// The sizes of the goal set and the intent in the first contract, which held 16 goals (its
/// intent had no model fields either).
const SIXTEEN_GOAL_SIZES: [usize; 2] = [goal_set_size(16), intent_size(16) - 8];

/// Names the layout of a payload that has the size of an older contract's message.
fn old_layout_hint(found: usize, expected: usize) -> String {
    if SIXTEEN_GOAL_SIZES.contains(&found) && !SIXTEEN_GOAL_SIZES.contains(&expected) {
        format!(
            " ({found} bytes is the 16-goal layout of the first contract; this one holds {MAX_GOALS} goals: update the peer)"
        )
    } else if found == INTENT_SIZE_BEFORE_MODEL_FIELDS && expected == intent_size(MAX_GOALS) {
        format!(
            " ({found} bytes is the intent without model_version and model_approaches; this layout appends them: update the peer)"
        )
    } else {
        String::new()
    }
}

/// The payload size of `topic`'s message (docs/interfaces.md, "Message layouts").
pub const fn size_of(topic: Topic) -> usize {
    match topic {
        Topic::HandPose => 80,
        Topic::Goals => goal_set_size(MAX_GOALS),
        Topic::Intent => intent_size(MAX_GOALS),
        Topic::Command => 112,
        Topic::RobotState => 64,
        Topic::JointState => 152,
        // version, count, pad, then the centres and the radii.
        Topic::Obstacles => 16 + 32 * MAX_OBSTACLES,
    }
}

/// Largest payload of any topic.
pub const MAX_SIZE: usize = size_of(Topic::Goals);

struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn u64(&mut self, v: u64) {
        self.buf[self.at..self.at + 8].copy_from_slice(&v.to_le_bytes());
        self.at += 8;
    }
    fn u32(&mut self, v: u32) {
        self.buf[self.at..self.at + 4].copy_from_slice(&v.to_le_bytes());
        self.at += 4;
    }
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.u64(x.to_bits());
        }
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn u64(&mut self) -> u64 {
        let mut b = [0u8; 8];
        b.copy_from_slice(&self.buf[self.at..self.at + 8]);
        self.at += 8;
        u64::from_le_bytes(b)
    }
    fn u32(&mut self) -> u32 {
        let mut b = [0u8; 4];
        b.copy_from_slice(&self.buf[self.at..self.at + 4]);
        self.at += 4;
        u32::from_le_bytes(b)
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    fn f64s<const N: usize>(&mut self) -> [f64; N] {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = self.f64();
        }
        v
    }
}

/// Writes `msg` into `buf` (at least [`MAX_SIZE`] bytes); returns the bytes written.
pub fn encode(msg: &Msg, buf: &mut [u8; MAX_SIZE]) -> usize {
    let mut w = Writer { buf, at: 0 };
    match msg {
        Msg::Pose(p) => {
            w.u64(p.seq);
            w.u64(p.stamp_ns);
            w.f64s(&p.position);
            w.f64s(&p.orientation);
            w.u32(p.buttons);
            w.u32(p.flags);
        }
        Msg::Goals(g) => {
            w.u64(g.version);
            w.u32(g.count);
            w.u32(g._pad);
            for id in g.ids {
                w.u32(id);
            }
            for p in &g.positions {
                w.f64s(p);
            }
        }
        Msg::Intent(i) => {
            w.u64(i.seq);
            w.u64(i.stamp_ns);
            w.u64(i.sent_ns);
            w.u64(i.goal_set_version);
            w.u32(i.count);
            w.u32(i.best);
            w.f64s(&[i.confidence]);
            w.f64s(&i.probabilities);
            w.f64s(&i.planned_velocity);
            w.u32(i.method);
            w.u32(i.flags);
            w.u32(i.model_version);
            w.u32(i.model_approaches);
        }
        Msg::Command(c) => {
            w.u64(c.seq);
            w.u64(c.stamp_ns);
            w.u64(c.sent_ns);
            w.f64s(&c.velocity);
            w.f64s(&c.user_velocity);
            w.f64s(&c.planned_velocity);
            w.f64s(&[c.alpha]);
            w.u32(c.goal_id);
            w.u32(c.flags);
        }
        Msg::State(s) => {
            w.u64(s.seq);
            w.u64(s.stamp_ns);
            w.f64s(&s.position);
            w.f64s(&s.velocity);
        }
        Msg::Joints(j) => {
            w.u64(j.seq);
            w.u64(j.stamp_ns);
            w.u32(j.count);
            w.u32(j.flags);
            w.f64s(&j.position);
            w.f64s(&j.velocity);
        }
        Msg::Obstacles(o) => {
            w.u64(o.version);
            w.u32(o.count);
            w.u32(o._pad);
            for c in &o.centers {
                w.f64s(c);
            }
            w.f64s(&o.radii);
        }
    }
    w.at
}

/// Reads the message of `topic` from `bytes`, which must be exactly its layout's size.
/// Values are not judged here: the runner validates every message it receives.
pub fn decode(topic: Topic, bytes: &[u8]) -> Result<Msg, WireError> {
    let expected = size_of(topic);
    if bytes.len() != expected {
        return Err(WireError::Length {
            message: type_name(topic),
            found: bytes.len(),
            expected,
        });
    }
    let mut r = Reader { buf: bytes, at: 0 };
    Ok(match topic {
        Topic::HandPose => Msg::Pose(HandPose {
            seq: r.u64(),
            stamp_ns: r.u64(),
            position: r.f64s(),
            orientation: r.f64s(),
            buttons: r.u32(),
            flags: r.u32(),
        }),
        Topic::Goals => {
            let mut g = GoalSet {
                version: r.u64(),
                count: r.u32(),
                _pad: r.u32(),
                ..GoalSet::default()
            };
            for id in &mut g.ids {
                *id = r.u32();
            }
            for p in g.positions.iter_mut().take(MAX_GOALS) {
                *p = r.f64s();
            }
            Msg::Goals(g)
        }
        Topic::Intent => Msg::Intent(Intent {
            seq: r.u64(),
            stamp_ns: r.u64(),
            sent_ns: r.u64(),
            goal_set_version: r.u64(),
            count: r.u32(),
            best: r.u32(),
            confidence: r.f64(),
            probabilities: r.f64s(),
            planned_velocity: r.f64s(),
            method: r.u32(),
            flags: r.u32(),
            model_version: r.u32(),
            model_approaches: r.u32(),
        }),
        Topic::Command => Msg::Command(Command {
            seq: r.u64(),
            stamp_ns: r.u64(),
            sent_ns: r.u64(),
            velocity: r.f64s(),
            user_velocity: r.f64s(),
            planned_velocity: r.f64s(),
            alpha: r.f64(),
            goal_id: r.u32(),
            flags: r.u32(),
        }),
        Topic::RobotState => Msg::State(RobotState {
            seq: r.u64(),
            stamp_ns: r.u64(),
            position: r.f64s(),
            velocity: r.f64s(),
        }),
        Topic::JointState => Msg::Joints(JointState {
            seq: r.u64(),
            stamp_ns: r.u64(),
            count: r.u32(),
            flags: r.u32(),
            position: r.f64s(),
            velocity: r.f64s(),
        }),
        Topic::Obstacles => {
            let mut o = ObstacleSet {
                version: r.u64(),
                count: r.u32(),
                _pad: r.u32(),
                ..ObstacleSet::default()
            };
            for c in &mut o.centers {
                *c = r.f64s();
            }
            o.radii = r.f64s();
            Msg::Obstacles(o)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples() -> Vec<Msg> {
        let mut g = GoalSet::from_positions(7, &[[0.1, 0.2, 0.3], [-1.0, 2.0, 3.5]]).unwrap();
        g.ids[1] = 42;
        vec![
            Msg::Pose(HandPose {
                seq: 3,
                stamp_ns: 5,
                position: [0.25, -0.5, 1.0],
                orientation: [0.0, 0.0, 0.6, 0.8],
                buttons: 9,
                flags: 1,
            }),
            Msg::Goals(g),
            Msg::Intent(Intent {
                seq: 11,
                best: 1,
                count: 2,
                confidence: 0.5,
                probabilities: {
                    let mut p = [0.0; MAX_GOALS];
                    p[0] = 0.25;
                    p[1] = 0.75;
                    p
                },
                planned_velocity: [0.1, 0.2, 0.3],
                method: 1,
                flags: 2,
                model_version: 3,
                model_approaches: 12,
                ..Intent::default()
            }),
            Msg::Command(Command {
                seq: 12,
                stamp_ns: 13,
                sent_ns: 14,
                velocity: [1.0, 2.0, 3.0],
                alpha: 0.4,
                goal_id: 42,
                flags: 1,
                ..Command::default()
            }),
            Msg::State(RobotState {
                seq: 1,
                stamp_ns: 2,
                position: [3.0; 3],
                velocity: [4.0; 3],
            }),
            Msg::Joints(JointState {
                seq: 5,
                stamp_ns: 6,
                count: 7,
                flags: 2,
                position: [0.5; ipc_types::MAX_JOINTS],
                velocity: [-0.25; ipc_types::MAX_JOINTS],
            }),
            Msg::Obstacles(
                ObstacleSet::from_spheres(3, &[([0.1, -0.2, 0.06], 0.04), ([0.0; 3], 1.5)])
                    .unwrap(),
            ),
        ]
    }

    #[test]
    fn every_message_round_trips_at_its_documented_size() {
        for m in samples() {
            let mut buf = [0u8; MAX_SIZE];
            let n = encode(&m, &mut buf);
            assert_eq!(n, size_of(m.topic()), "{}", m.type_name());
            assert_eq!(decode(m.topic(), &buf[..n]), Ok(m));
        }
    }

    #[test]
    fn fields_sit_at_the_readme_offsets_little_endian() {
        let mut buf = [0u8; MAX_SIZE];
        let cmd = samples()[3];
        encode(&cmd, &mut buf);
        // Command.alpha at 96, goal_id at 104, flags at 108.
        assert_eq!(buf[96..104], 0.4f64.to_le_bytes());
        assert_eq!(buf[104..108], 42u32.to_le_bytes());
        assert_eq!(buf[108..112], 1u32.to_le_bytes());
        let pose = samples()[0];
        encode(&pose, &mut buf);
        // HandPose.orientation[3] at 64, flags at 76.
        assert_eq!(buf[64..72], 0.8f64.to_le_bytes());
        assert_eq!(buf[76..80], 1u32.to_le_bytes());
        let goals = samples()[1];
        encode(&goals, &mut buf);
        // GoalSet.ids[1] at 20, positions[1][2] at 528 + 24 + 16.
        assert_eq!(buf[20..24], 42u32.to_le_bytes());
        assert_eq!(buf[568..576], 3.5f64.to_le_bytes());
        let intent = samples()[2];
        encode(&intent, &mut buf);
        // Intent.flags at 1100, model_version at 1104, model_approaches at 1108.
        assert_eq!(buf[1100..1104], 2u32.to_le_bytes());
        assert_eq!(buf[1104..1108], 3u32.to_le_bytes());
        assert_eq!(buf[1108..1112], 12u32.to_le_bytes());
    }

    #[test]
    fn a_payload_of_the_wrong_length_is_refused_by_name() {
        let e = decode(Topic::HandPose, &[0u8; 79]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "HandPose: payload of 79 bytes, the layout has 80"
        );
        assert!(decode(Topic::Command, &[0u8; 113]).is_err());
        assert!(decode(Topic::Goals, &[]).is_err());
    }

    #[test]
    fn a_sixteen_goal_payload_is_refused_naming_its_layout() {
        for (topic, old) in [(Topic::Goals, 464), (Topic::Intent, 208)] {
            let e = decode(topic, &vec![0u8; old]).unwrap_err().to_string();
            assert!(e.contains("16-goal layout"), "{e}");
            assert!(
                e.contains(&format!("the layout has {}", size_of(topic))),
                "{e}"
            );
        }
        let e = decode(Topic::Goals, &[0u8; 10]).unwrap_err().to_string();
        assert!(!e.contains("16-goal"), "{e}");
    }

    #[test]
    fn an_intent_without_the_model_fields_is_refused_naming_them() {
        assert_eq!(size_of(Topic::Intent), 1112);
        let e = decode(Topic::Intent, &[0u8; 1104]).unwrap_err().to_string();
        assert!(
            e.contains("without model_version and model_approaches"),
            "{e}"
        );
        assert!(e.contains("the layout has 1112"), "{e}");
        assert!(!e.contains("16-goal"), "{e}");
    }
}
