//! The study's per-step code allocates nothing: the operator's step, the none-of-these-goals
//! detector, the hindsight peer's action and the agreement arbitration, counted with a global allocator on the thread
//! that runs them.

use std::sync::Arc;

use glam::DVec3;
use shared_intent::assist::{Arbitration, AssistConfig, Prediction};
use shared_intent::behavior::Gmr;
use shared_intent::eval::hindsight::{expected_action, hindsight_blend};
use shared_intent::eval::operator::{Operator, OperatorConfig};
use shared_intent::eval::scenario::user_params;
use shared_intent::eval::unknown_goal::{UnknownGoalConfig, UnknownGoalDetector};
use shared_intent::intent::Posterior;
use shared_intent_testkit::alloc_count::allocations_in;

#[test]
fn study_steps_do_not_allocate() {
    let own = Arc::new(Gmr::new(&user_params()).unwrap_or_else(|e| panic!("{e}")));
    let goals = [DVec3::new(0.2, 0.0, 0.1), DVec3::new(-0.2, 0.0, 0.1)];
    let mut op = Operator::new(
        DVec3::new(0.1, -0.4, 0.02),
        goals[1],
        OperatorConfig::builtin("degraded").unwrap_or_else(|e| panic!("{e}")),
    )
    .change_mind_at(30, goals[0]);
    let mut arb = Arbitration::new(AssistConfig::default());
    let mut det = UnknownGoalDetector::new(UnknownGoalConfig::default());
    let cfg = AssistConfig::default();
    let mut post = Posterior {
        count: 2,
        ..Posterior::default()
    };
    post.probabilities[0] = 0.3;
    post.probabilities[1] = 0.7;
    let mut x = DVec3::new(0.1, -0.4, 0.02);
    let mut checksum = 0.0;
    let ((), n) = allocations_in(|| {
        for _ in 0..300 {
            let o = op.step(x);
            let gate = det.update(&own, &goals, x, o.command, 0.02);
            let a = expected_action(&own, x, &goals, &post, &cfg);
            let b = hindsight_blend(&cfg, o.command, a, 0.6 * gate);
            let c = arb.step(o.command, a, Prediction::new(0.7, f64::INFINITY), 0.02);
            x += (b.velocity + c.velocity) * 0.01;
            checksum += b.alpha + c.alpha;
        }
    });
    assert!(checksum.is_finite());
    assert_eq!(n, 0, "{n} allocations in 300 study steps");
}
