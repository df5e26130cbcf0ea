//! The default input device: the simulated user of the evaluation layer, picking cubes from
//! the table into bins over and over. Each approach heads for one bin and changes its mind
//! 0.8 s in (the paper's 40th step at 50 Hz); between approaches the hand returns to the
//! next cube, during which there is no intended goal.

use std::sync::Arc;

use glam::DVec3;

use super::source::{PoseSource, SourcePose};
use crate::behavior::Gmr;
use crate::eval::scenario::{user_params, CHANGE_STEP};
use crate::eval::{SimUserConfig, SimulatedUser};

/// Where the cubes lie (the two-bins scene: in front of the bins, on the blue bin's side).
const CUBES: [[f64; 3]; 8] = [
    [0.05, -0.45, 0.02],
    [0.15, -0.30, 0.02],
    [0.25, -0.45, 0.02],
    [0.35, -0.30, 0.02],
    [0.05, -0.30, 0.02],
    [0.15, -0.45, 0.02],
    [0.25, -0.30, 0.02],
    [0.35, -0.45, 0.02],
];

/// Where the simulated user's hand starts: the first cube.
pub const FIRST_POSITION: [f64; 3] = CUBES[0];

/// The middle of the generated scene (its cubes and goals): where an arm's home pose goes.
pub fn scene_centre(goal_count: usize) -> [f64; 3] {
    let goals = scene_goals(goal_count);
    let all: Vec<[f64; 3]> = CUBES.iter().copied().chain(goals).collect();
    let n = all.len() as f64;
    let mut c = [0.0; 3];
    for p in &all {
        for k in 0..3 {
            c[k] += p[k] / n;
        }
    }
    c
}

/// The goals of a generated scene: the two bins (blue right, red left, 0.4 m apart) for two
/// goals, otherwise `n` bins evenly along the same line, 0.6 m wide.
pub fn scene_goals(n: usize) -> Vec<[f64; 3]> {
    match n {
        0 => vec![],
        1 => vec![[0.2, 0.0, 0.1]],
        2 => vec![[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]],
        _ => (0..n)
            .map(|i| [0.3 - 0.6 * i as f64 / (n - 1) as f64, 0.0, 0.1])
            .collect(),
    }
}

enum Phase {
    Approach(Box<SimulatedUser>),
    Return { from: DVec3, to: DVec3, step: usize },
}

/// An endless sequence of approaches of the simulated user.
pub struct SimSource {
    own: Arc<Gmr>,
    goals: Vec<[f64; 3]>,
    goal_vecs: Vec<DVec3>,
    cfg: SimUserConfig,
    change_step: usize,
    return_steps: usize,
    approach: usize,
    position: DVec3,
    phase: Phase,
}

impl SimSource {
    /// At `rate_hz`, with `seed` for the noise; the first approach starts at the first cube.
    pub fn new(goals: Vec<[f64; 3]>, rate_hz: f64, seed: u64) -> anyhow::Result<Self> {
        anyhow::ensure!(
            !goals.is_empty(),
            "the simulated user needs at least one goal"
        );
        let own = Arc::new(Gmr::new(&user_params())?);
        let cfg = SimUserConfig {
            rate_hz,
            seed,
            max_steps: (20.0 * rate_hz) as usize,
            ..SimUserConfig::default()
        };
        let scale = rate_hz / 50.0;
        let goal_vecs: Vec<DVec3> = goals.iter().map(|g| DVec3::from_array(*g)).collect();
        let start = DVec3::from_array(CUBES[0]);
        let mut s = Self {
            own,
            goals,
            goal_vecs,
            cfg,
            change_step: ((CHANGE_STEP as f64) * scale).round() as usize,
            return_steps: (0.5 * rate_hz).round().max(1.0) as usize,
            approach: 0,
            position: start,
            phase: Phase::Return {
                from: start,
                to: start,
                step: usize::MAX,
            },
        };
        s.phase = s.start_approach(start);
        Ok(s)
    }

    /// Approach k heads for goal (k + 1) mod n and turns to goal k mod n.
    fn start_approach(&mut self, start: DVec3) -> Phase {
        let n = self.goals.len();
        let k = self.approach;
        let cfg = SimUserConfig {
            seed: self.cfg.seed.wrapping_add(k as u64),
            ..self.cfg
        };
        let mut user = SimulatedUser::new(
            self.own.clone(),
            self.goal_vecs.clone(),
            start,
            (k + 1) % n,
            cfg,
        );
        if n > 1 {
            user = user.change_goal_at(self.change_step, k % n);
        }
        Phase::Approach(Box::new(user))
    }
}

impl PoseSource for SimSource {
    fn goals(&self) -> &[[f64; 3]] {
        &self.goals
    }

    fn next_pose(&mut self) -> Option<SourcePose> {
        loop {
            match &mut self.phase {
                Phase::Approach(user) => match user.next_sample() {
                    Some(s) => {
                        self.position = s.position;
                        return Some(SourcePose {
                            position: s.position.to_array(),
                            true_goal: Some(s.goal as u32),
                        });
                    }
                    None => {
                        self.approach += 1;
                        let to = DVec3::from_array(CUBES[self.approach % CUBES.len()]);
                        self.phase = Phase::Return {
                            from: self.position,
                            to,
                            step: 0,
                        };
                    }
                },
                Phase::Return { from, to, step } => {
                    if *step >= self.return_steps {
                        let start = *to;
                        self.phase = self.start_approach(start);
                        continue;
                    }
                    // A smooth (minimum-jerk) return, no intended goal.
                    let s = *step as f64 / self.return_steps as f64;
                    let b = 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
                    let p = *from + (*to - *from) * b;
                    *step += 1;
                    self.position = p;
                    return Some(SourcePose {
                        position: p.to_array(),
                        true_goal: None,
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn approaches_change_their_mind_and_repeat() {
        let mut s = SimSource::new(scene_goals(2), 50.0, 3).unwrap();
        let poses: Vec<SourcePose> = (0..2000).filter_map(|_| s.next_pose()).collect();
        assert_eq!(poses.len(), 2000, "endless");
        // First approach: red (1), then blue (0) from step 40 on.
        assert_eq!(poses[0].true_goal, Some(1));
        assert_eq!(poses[39].true_goal, Some(1));
        assert_eq!(poses[40].true_goal, Some(0));
        assert!(
            poses.iter().any(|p| p.true_goal.is_none()),
            "returns between approaches"
        );
        // The hand moves continuously: no jump above 5 cm between samples at 50 Hz.
        for w in poses.windows(2) {
            let d = DVec3::from_array(w[1].position).distance(DVec3::from_array(w[0].position));
            assert!(d < 0.05, "jump of {d} m");
        }
        assert_eq!(scene_goals(4).len(), 4);
        assert_eq!(scene_goals(4)[0], [0.3, 0.0, 0.1]);
    }
}
