//! The per-pose path of `infer` and `blend` allocates nothing once running: a counting global
//! allocator watches many steps after warm-up, on the thread that runs them.

use std::sync::Arc;

use ipc_types::{GoalSet, HandPose, Intent};
use shared_intent::behavior::{Component, Gmr, SedsParams};
use shared_intent::services::blend_step::BlendStep;
use shared_intent::services::config::InferConfig;
use shared_intent::services::infer_step::InferStep;
use shared_intent::services::predictor;
use shared_intent_testkit::alloc_count::allocations_in;

fn gmr() -> Arc<Gmr> {
    // Two components so the GMR weighting is exercised.
    let c = |mx: f64, a: f64| Component {
        prior: 0.5,
        mu_x: vec![mx, 0.0, 0.0],
        sigma_x: vec![0.02, 0.0, 0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 0.02],
        a: vec![a, 0.0, 0.0, 0.0, a, 0.0, 0.0, 0.0, a],
    };
    let params = SedsParams {
        dim: 3,
        components: vec![c(-0.1, -1.5), c(0.1, -2.5)],
    };
    Arc::new(Gmr::new(&params).expect("valid model"))
}

fn pose(seq: u64) -> HandPose {
    let t = seq as f64 * 0.001;
    HandPose {
        seq,
        stamp_ns: 1_000_000_000 + seq * 1_000_000,
        position: [0.3 * t.sin(), -0.2 + 0.1 * t, 0.05 * t.cos()],
        ..HandPose::default()
    }
}

#[test]
fn infer_and_blend_steps_do_not_allocate() {
    // The counter itself works: a deliberate allocation is seen.
    let (_, n) = allocations_in(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    assert!(n >= 1, "the counting allocator saw no allocation");
    let goals = GoalSet::from_positions(
        1,
        &[
            [0.3, 0.0, 0.0],
            [-0.3, 0.0, 0.0],
            [0.0, 0.3, 0.1],
            [0.0, -0.3, 0.2],
        ],
    )
    .expect("4 goals");
    for method in ["sdd", "spd", "amnesic", "memory"] {
        let cfg = InferConfig {
            method: method.into(),
            ..InferConfig::default()
        };
        let g = gmr();
        let built = predictor::build(&cfg, g.clone()).expect("predictor");
        let mut infer = InferStep::new(built, g, Default::default(), 1_000_000);
        infer.set_goals(&goals);
        let mut blend = BlendStep::new(Default::default(), 5_000_000, 1_000_000);
        blend.set_goals(&goals);
        let mut last = Intent::default();
        let mut run = |from: u64, to: u64, last: &mut Intent| {
            for s in from..to {
                let p = pose(s);
                infer.observe(&p);
                let mut intent = infer.infer(&p, false);
                intent.sent_ns = p.stamp_ns + 10_000;
                let pending = blend.on_pose(&p);
                let cmd = blend.command(&pending, Some(&intent), p.stamp_ns + 20_000);
                std::hint::black_box(&cmd);
                *last = intent;
            }
        };
        run(0, 500, &mut last); // warm-up: window fills, scratch grows to size
        let ((), n) = allocations_in(|| run(500, 5_500, &mut last));
        assert_eq!(n, 0, "{method}: {n} allocations in 5000 steps");
        // The steps did real work: a goal was predicted with a plan.
        assert_ne!(last.best, ipc_types::NONE, "{method}");
        assert_eq!(last.count, 4);
    }
}
