//! The arm's links in the scene: the joints read from `joint_state` and where the arm's
//! base stands, as plain values, so the placement and the pairing with the robot's state
//! are unit-tested without a pipeline.

use ipc_types::{JointState, RobotState};
use shared_intent_core::arm::{Placement, JOINTS, PANDA};

/// Where the arm's base stands, as `actuate` was configured (`[actuate] arm_centre` or
/// `start`, and `arm_yaw`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmOptions {
    /// Where the arm's home pose puts the hand (`arm_centre`, else `start`). `None`: the
    /// base is found from the first joint state and robot state of one command (the hand
    /// where the robot says, the joints as the arm says), with `yaw`.
    pub centre: Option<[f64; 3]>,
    pub yaw: f64,
}

impl Default for ArmOptions {
    fn default() -> Self {
        Self {
            centre: None,
            yaw: shared_intent_core::arm::DEFAULT_ARM_YAW,
        }
    }
}

/// The arm's joints and where its base stands.
#[derive(Debug, Clone)]
pub struct ArmView {
    yaw: f64,
    joints: Option<JointState>,
    placement: Option<Placement>,
    /// The robot state of the newest command, to find the base from when not configured,
    /// and the one before: a frame drawn between a command's robot state and its joint
    /// state draws the robot of the joints' command, so the arm ends at the robot.
    robot: Option<RobotState>,
    previous_robot: Option<RobotState>,
    /// Said once: a joint state of another arm than the Panda is not drawn.
    refused: bool,
}

fn joints_of(j: &JointState) -> [f64; JOINTS] {
    let mut q = [0.0; JOINTS];
    q.copy_from_slice(&j.position[..JOINTS]);
    q
}

impl ArmView {
    pub fn new(opts: ArmOptions) -> Self {
        Self {
            yaw: opts.yaw,
            joints: None,
            placement: opts.centre.map(|c| Placement::home_at(&PANDA, c, opts.yaw)),
            robot: None,
            previous_robot: None,
            refused: false,
        }
    }

    pub fn on_state(&mut self, s: &RobotState) {
        self.previous_robot = self.robot.replace(*s);
        self.place();
    }

    /// The arm's joints. Only the Panda's seven are drawn (the one arm the core models);
    /// the first other one returns the line to log.
    pub fn on_joints(&mut self, j: &JointState) -> Option<String> {
        if j.count as usize != JOINTS {
            return (!std::mem::replace(&mut self.refused, true)).then(|| {
                format!(
                    "joint_state with {} joints: only the Panda's {JOINTS} are drawn",
                    j.count
                )
            });
        }
        self.joints = Some(*j);
        self.place();
        None
    }

    /// The base from a joint state and a robot state of the same command, when the
    /// placement was not configured: where the hand is less where the joints put it.
    fn place(&mut self) {
        let (Some(j), Some(r)) = (&self.joints, &self.robot) else {
            return;
        };
        if self.placement.is_some() || j.seq != r.seq {
            return;
        }
        let turned = Placement {
            origin: [0.0; 3],
            yaw: self.yaw,
        };
        let at = turned.to_pipeline(PANDA.chain.forward(&joints_of(j)).position);
        self.placement = Some(Placement {
            origin: [0, 1, 2].map(|k| r.position[k] - at[k]),
            yaw: self.yaw,
        });
    }

    /// The arm's skeleton in the pipeline's frame, once joints and a placement are known.
    pub fn points(&self) -> Option<Vec<[f64; 3]>> {
        let (j, p) = (self.joints.as_ref()?, self.placement.as_ref()?);
        let skeleton = PANDA.chain.skeleton(&joints_of(j));
        Some(skeleton.iter().map(|&s| p.to_pipeline(s)).collect())
    }

    /// Where the robot is drawn: `latest`, or the robot state before it when the arm's
    /// joints are of that command (the latest one's joint state not read yet).
    pub fn robot_drawn(&self, latest: Option<[f64; 3]>) -> Option<[f64; 3]> {
        let joints_seq = self.joints.map(|j| j.seq);
        match (self.robot, self.previous_robot) {
            (Some(r), Some(p)) if joints_seq != Some(r.seq) && joints_seq == Some(p.seq) => {
                Some(p.position)
            }
            _ => latest,
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// A Panda joint state at `q` (also the painter's tests').
    pub(in crate::services::view) fn joints(seq: u64, q: [f64; JOINTS]) -> JointState {
        let mut j = JointState {
            seq,
            count: JOINTS as u32,
            ..JointState::default()
        };
        j.position[..JOINTS].copy_from_slice(&q);
        j
    }

    fn state(seq: u64, position: [f64; 3]) -> RobotState {
        RobotState {
            seq,
            position,
            ..RobotState::default()
        }
    }

    #[test]
    fn the_arm_is_placed_as_configured() {
        let centre = [0.1, -0.2, 0.3];
        let mut a = ArmView::new(ArmOptions {
            centre: Some(centre),
            ..ArmOptions::default()
        });
        assert!(a.points().is_none());
        assert_eq!(a.on_joints(&joints(1, PANDA.home)), None);
        let pts = a.points().expect("the arm");
        assert_eq!(pts.len(), JOINTS + 3);
        let tip = pts[pts.len() - 1];
        for k in 0..3 {
            assert!((tip[k] - centre[k]).abs() < 1e-12, "{tip:?}");
        }
    }

    #[test]
    fn without_a_placement_the_base_comes_from_one_command_s_states() {
        let mut a = ArmView::new(ArmOptions::default());
        let q = [0.2, -0.5, 0.1, -2.2, 0.0, 1.8, 0.6];
        a.on_joints(&joints(7, q));
        let hand = [0.4, 0.5, 0.1];
        a.on_state(&state(6, hand));
        assert!(a.points().is_none(), "states of two commands");
        a.on_state(&state(7, hand));
        let pts = a.points().expect("the arm");
        let tip = pts[pts.len() - 1];
        for k in 0..3 {
            assert!((tip[k] - hand[k]).abs() < 1e-12, "{tip:?}");
        }
        // Between the robot state of command 8 and its joint state, the robot of the
        // joints' command is drawn, where the arm ends.
        a.on_state(&state(8, [0.41, 0.5, 0.1]));
        assert_eq!(a.robot_drawn(Some([0.41, 0.5, 0.1])), Some(hand));
        a.on_joints(&joints(8, q));
        assert_eq!(
            a.robot_drawn(Some([0.41, 0.5, 0.1])),
            Some([0.41, 0.5, 0.1])
        );
    }

    #[test]
    fn another_arm_s_joints_are_said_once_and_not_drawn() {
        let mut a = ArmView::new(ArmOptions {
            centre: Some([0.0; 3]),
            ..ArmOptions::default()
        });
        let mut j = joints(1, PANDA.home);
        j.count = 6;
        assert!(a.on_joints(&j).is_some_and(|m| m.contains("6 joints")));
        assert_eq!(a.on_joints(&j), None);
        assert!(a.points().is_none());
    }
}
