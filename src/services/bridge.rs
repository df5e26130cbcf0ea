//! The `bridge` stage: forwards one direction of chosen topics between this host's iceoryx2
//! pipeline and the other host, as an ordinary stage on the runner (the transport it runs on,
//! a [`crate::runtime::crossing::Crossing`], reads one side and writes the other). The runner
//! validates, sequence-checks and times what it forwards like any stage's input; the network
//! transport has already judged freshness on arrival and put the stamps on this host's clock.
//!
//! Two more duties than forwarding:
//! - toward the network, the goal set is sent again every `goals_every_ns`: Zenoh keeps no
//!   history, and a robot side that starts (or reconnects) after the operator announced its
//!   goals would otherwise never get them;
//! - from the network, silence of the main input past its deadline is logged once per
//!   silence: the robot side's stages stop on their own deadlines (actuate's command
//!   timeout), the bridge says why.

use ipc_types::{GoalSet, Topic};

use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Stage, StageError, WaitFor};

/// A bridge direction's own figures in its report ([`ServiceReport::figures`]).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct BridgeFigures {
    /// Messages forwarded, every topic.
    pub forwarded: u64,
    /// Times the main input from the network fell silent past its deadline.
    pub link_silences: u64,
    /// Times the goal set was re-announced toward the network.
    pub goals_republished: u64,
}

/// One direction of the bridge.
pub struct BridgeStage {
    role: &'static str,
    topics: Vec<Topic>,
    /// Re-announce the goal set this often (toward the network only), ns.
    goals_every_ns: Option<u64>,
    /// Declared silence deadline of the main input (from the network only), ns.
    silence_ns: Option<u64>,
    goals: Option<GoalSet>,
    last_goals_ns: u64,
    figures: BridgeFigures,
}

impl BridgeStage {
    /// Forwards `topics` (the first is the main input, which the runner sleeps on). `role`
    /// names the direction in logs and reports.
    pub fn new(role: &'static str, topics: Vec<Topic>) -> Result<Self, StageError> {
        if topics.is_empty() {
            return Err(StageError::Refused(format!("{role}: no topics to forward")));
        }
        Ok(Self {
            role,
            topics,
            goals_every_ns: None,
            silence_ns: None,
            goals: None,
            last_goals_ns: 0,
            figures: BridgeFigures::default(),
        })
    }

    /// Toward the network: re-announce the goal set every `ns`.
    pub fn reannouncing_goals(mut self, ns: u64) -> Self {
        self.goals_every_ns = Some(ns.max(1));
        self
    }

    /// From the network: log silence of the main input after `ns`.
    pub fn watching_silence(mut self, ns: u64) -> Self {
        self.silence_ns = Some(ns.max(1));
        self
    }

    fn output_of(&self, topic: Topic) -> Option<usize> {
        self.topics.iter().position(|&t| t == topic)
    }
}

impl Stage for BridgeStage {
    fn role(&self) -> &'static str {
        self.role
    }

    fn inputs(&self) -> Vec<InputSpec> {
        self.topics
            .iter()
            .enumerate()
            .map(|(i, &t)| {
                if i == 0 {
                    let main = InputSpec::main(t);
                    match self.silence_ns {
                        Some(d) if t != Topic::Goals => main.with_deadline(d),
                        _ => main,
                    }
                } else {
                    InputSpec::side(t)
                }
            })
            .collect()
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        self.topics.iter().map(|&t| OutputSpec::main(t)).collect()
    }

    fn on_message(&mut self, _input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        let Some(out) = self.output_of(msg.topic()) else {
            return Ok(());
        };
        if let Msg::Goals(g) = msg {
            self.goals = Some(*g);
            self.last_goals_ns = ctx.now_ns;
        }
        ctx.send(out, *msg);
        self.figures.forwarded += 1;
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, _ctx: &mut Ctx) -> Result<(), StageError> {
        self.figures.link_silences += 1;
        let ms = self.silence_ns.unwrap_or(0) as f64 * 1e-6;
        eprintln!(
            "{}: no {} from the other host for {ms:.0} ms (link down, stalled or the peer \
             gone): the stages behind stop on their own deadlines",
            self.role,
            self.topics[input].suffix()
        );
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        let (Some(every), Some(g), Some(out)) = (
            self.goals_every_ns,
            self.goals,
            self.output_of(Topic::Goals),
        ) else {
            return Ok(false);
        };
        if ctx.now_ns < self.last_goals_ns + every {
            return Ok(false);
        }
        self.last_goals_ns = ctx.now_ns;
        ctx.send(out, Msg::Goals(g));
        self.figures.goals_republished += 1;
        Ok(true)
    }

    fn wait_for(&self, _now_ns: u64) -> WaitFor {
        let w = WaitFor::input(0);
        match (self.goals_every_ns, self.goals) {
            (Some(every), Some(_)) => w.until(self.last_goals_ns + every),
            _ => w,
        }
    }

    fn finish(&mut self, report: &mut ServiceReport) -> Result<(), StageError> {
        report.set_figures(&self.figures)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::runtime::stage::StepHarness;
    use ipc_types::HandPose;

    #[test]
    fn forwards_each_topic_to_its_own_output_and_reannounces_the_goal_set() {
        let mut b = BridgeStage::new("bridge-out", vec![Topic::HandPose, Topic::Goals])
            .unwrap()
            .reannouncing_goals(1_000);
        let mut h = StepHarness::new("bridge-out");
        let pose = Msg::Pose(HandPose {
            seq: 1,
            stamp_ns: 1,
            ..HandPose::default()
        });
        let goals = Msg::Goals(GoalSet::from_positions(3, &[[0.0; 3]]).unwrap());
        h.at(10, |c| b.on_message(0, &pose, c)).unwrap();
        h.at(20, |c| b.on_message(1, &goals, c)).unwrap();
        assert_eq!(h.sent, vec![(0, pose), (1, goals)]);
        assert_eq!(b.wait_for(20).until_ns, Some(1_020));
        assert!(!h.at(500, |c| b.process(c)).unwrap());
        assert!(h.at(1_020, |c| b.process(c)).unwrap());
        assert_eq!(h.sent.last(), Some(&(1, goals)));
        assert_eq!(b.figures.goals_republished, 1);
    }

    #[test]
    fn only_the_main_input_from_the_network_has_a_deadline() {
        let b = BridgeStage::new("bridge-in", vec![Topic::HandPose, Topic::Goals])
            .unwrap()
            .watching_silence(50_000_000);
        let ins = b.inputs();
        assert_eq!(ins[0].deadline_ns, Some(50_000_000));
        assert!(ins[0].wake && ins[0].sequenced);
        assert_eq!(ins[1].deadline_ns, None);
        assert!(BridgeStage::new("x", vec![]).is_err());
    }
}
