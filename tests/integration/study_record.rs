//! `record` with its default options records the demonstrations of the simulated operator:
//! its hand poses, fed through the recording segmenter's pure API with `record`'s default
//! settings, come out as one demonstration per approach, each ending at its goal. The
//! `expert` profile (continuous control): an intermittent operator's pause between a reach
//! and its correction is a rest too, which `--rest-time` must then exceed.

use glam::DVec3;
use shared_intent::eval::operator::{Operator, OperatorConfig};
use shared_intent::workflow::segment::{SegmentEvent, SegmentOptions, Segmenter};

/// `record`'s defaults (src/cli/record.rs): rest within 0.01 m for 0.2 s, stop below
/// 0.02 m/s, at least 10 samples and 0.05 m; it keeps approaches ending within 0.05 m of a
/// goal.
const GOAL_RADIUS: f64 = 0.05;

#[test]
fn default_segmentation_cuts_one_demonstration_per_approach() {
    let goals = [
        DVec3::new(0.2, 0.0, 0.1),
        DVec3::new(-0.2, 0.0, 0.1),
        DVec3::new(0.1, -0.3, 0.02),
        DVec3::new(0.2, 0.0, 0.1),
    ];
    let mut seg = Segmenter::new(SegmentOptions::default());
    let dt = 0.02;
    let mut t = 0.0;
    let mut hand = DVec3::new(0.05, -0.45, 0.02);
    let mut finished = Vec::new();
    let feed = |seg: &mut Segmenter, t: f64, p: DVec3, out: &mut Vec<_>| {
        if let Some(SegmentEvent::Finished(s)) = seg.push(t, p, 0) {
            out.push(s);
        }
    };
    // The operator rests before its first approach (as anyone waiting to start does).
    for _ in 0..25 {
        feed(&mut seg, t, hand, &mut finished);
        t += dt;
    }
    for (i, goal) in goals.iter().enumerate() {
        let cfg = OperatorConfig {
            seed: 11 + i as u64,
            ..OperatorConfig::builtin("expert").unwrap_or_else(|e| panic!("{e}"))
        };
        // Unassisted, position control: the robot goes where the hand goes.
        let mut op = Operator::new(hand, *goal, cfg);
        let mut robot = hand;
        for _ in 0..2000 {
            let o = op.step(robot);
            feed(&mut seg, t, o.hand, &mut finished);
            t += dt;
            robot += o.command * dt;
            hand = o.hand;
            if o.done {
                break;
            }
        }
    }
    assert_eq!(finished.len(), goals.len(), "{finished:?}");
    for (s, g) in finished.iter().zip(goals) {
        let end = s.positions.last().copied().unwrap_or(DVec3::INFINITY);
        assert!(end.distance(g) < GOAL_RADIUS, "ends {end} for goal {g}");
        assert!(s.path_length() > 0.1, "{}", s.path_length());
    }
}
