//! Predictors, planner and blend on raw bit patterns (every NaN payload, subnormal and
//! infinity): the posterior stays a finite distribution, u* finite and within the limit.
#![no_main]

use std::sync::Arc;

use glam::DVec3;
use libfuzzer_sys::fuzz_target;
use shared_intent::assist::{blend, plan, AssistConfig};
use shared_intent::behavior::Model;
use shared_intent::intent::{
    build_predictor, Method, Observation, Posterior, PredictorConfig, Window, MAX_GOALS,
};

fn model() -> &'static Model {
    static MODEL: std::sync::OnceLock<Model> = std::sync::OnceLock::new();
    MODEL.get_or_init(|| {
        shared_intent::services::defaults::model().unwrap_or_else(|e| panic!("{e:#}"))
    })
}

fuzz_target!(|data: &[u8]| {
    let Some((&head, rest)) = data.split_first() else {
        return;
    };
    let method = Method::ALL[usize::from(head & 3)];
    let goals = 1 + usize::from(head >> 2) % MAX_GOALS;
    let mut f = rest
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])));
    let mut v3 = || Some(DVec3::new(f.next()?, f.next()?, f.next()?));
    let mut goal_set = Vec::with_capacity(goals);
    for _ in 0..goals {
        match v3() {
            Some(g) => goal_set.push(g),
            None => return,
        }
    }
    let cfg = PredictorConfig {
        window: 4,
        ..Default::default()
    };
    let gmr = Arc::new(model().gmr().clone());
    let mut p = build_predictor(method, &cfg, gmr.clone());
    p.set_goals(&goal_set);
    let mut w = Window::new(cfg.window);
    let mut out = Posterior::default();
    let assist = AssistConfig::default();
    let mut seq = 0;
    while let (Some(pos), Some(vel), Some(t)) = (v3(), v3(), v3()) {
        w.push(Observation {
            seq,
            time: t.x,
            position: pos,
            velocity: vel,
        });
        seq += 1;
        p.step(&w, &mut out);
        assert_eq!(out.count, goals);
        assert!(out.probabilities.iter().all(|v| v.is_finite() && *v >= 0.0));
        let sum: f64 = out.probabilities[..goals].iter().sum();
        assert!((sum - 1.0).abs() <= 1e-9, "sum {sum}");
        assert!((0.0..=1.0).contains(&out.confidence));
        let planned = match out.best {
            Some(b) => plan(&gmr, pos, goal_set[b], &assist),
            None => DVec3::ZERO,
        };
        let u = blend(&assist, vel, planned, t.y);
        assert!(u.velocity.is_finite() && u.velocity.length() <= assist.speed_limit);
        assert!((0.0..=assist.alpha_max).contains(&u.alpha));
    }
});
