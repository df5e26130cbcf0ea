//! After warm-up, a predictor step allocates nothing: counted with a global allocator in this
//! test binary of its own, and only on the thread that runs the steps (the test harness's
//! own threads may allocate at any time).

use std::sync::Arc;

use glam::DVec3;
use shared_intent::behavior::{Component, Gmr, SedsParams};
use shared_intent::intent::{
    build_predictor, Method, Observation, Posterior, PredictorConfig, Window,
};
use shared_intent_testkit::alloc_count::allocations_in;

fn model(k: usize) -> Arc<Gmr> {
    let components = (0..k)
        .map(|i| {
            let w = 0.3 * i as f64;
            Component {
                prior: 1.0 / k as f64,
                mu_x: vec![0.1 * i as f64, -0.2, 0.05],
                sigma_x: vec![0.04, 0.0, 0.0, 0.0, 0.04, 0.0, 0.0, 0.0, 0.04],
                a: vec![-2.0, -2.0 * w, 0.0, 2.0 * w, -2.0, 0.0, 0.0, 0.0, -2.0],
            }
        })
        .collect();
    let p = SedsParams { dim: 3, components };
    // With a training ė, so the likelihood predictor's default fits its mixture to it.
    let gmr = Gmr::new(&p).unwrap_or_else(|e| panic!("{e}"));
    Arc::new(gmr.with_train_edot(Some(0.05)))
}

#[test]
fn no_predictor_allocates_per_step_after_warm_up() {
    // The counter itself works: a deliberate allocation is seen.
    let (_, n) = allocations_in(|| std::hint::black_box(Vec::<u8>::with_capacity(16)));
    assert!(n >= 1, "the counting allocator saw no allocation");

    let gmr = model(8);
    // 8 goals, and 128 (the most a goal set holds: SPD skips most of them and gathers the
    // rest into its scratch lanes).
    for count in [8, 128] {
        steps_do_not_allocate(&gmr, count);
    }
}

fn steps_do_not_allocate(gmr: &Arc<Gmr>, count: usize) {
    let goals: Vec<DVec3> = (0..count)
        .map(|i| DVec3::new(0.1 * (i % 8) as f64 - 0.4, 0.3 + 0.05 * (i / 8) as f64, 0.1))
        .collect();
    let cfg = PredictorConfig {
        window: 20,
        ..Default::default()
    };
    // Every method with the defaults, and the likelihood predictor's product form too.
    let mut product = cfg.clone();
    product.likelihood.inside_from_model = false;
    let runs = Method::ALL
        .iter()
        .map(|&m| (m, cfg.clone()))
        .chain([(Method::Likelihood, product)]);
    for (method, cfg) in runs {
        let mut p = build_predictor(method, &cfg, gmr.clone());
        p.set_goals(&goals);
        let mut window = Window::new(cfg.window);
        let mut out = Posterior::default();
        let obs = |i: usize| Observation {
            seq: i as u64,
            time: i as f64 * 0.02,
            position: DVec3::new(0.01 * i as f64, -0.5 + 0.01 * i as f64, 0.02),
            velocity: DVec3::new(0.5, 0.5, 0.0),
        };
        // Warm-up: fill the window once.
        for i in 0..cfg.window {
            window.push(obs(i));
            p.step(&window, &mut out);
        }
        let ((), n) = allocations_in(|| {
            for i in cfg.window..cfg.window + 200 {
                window.push(obs(i));
                p.step(&window, &mut out);
            }
            // A reset and a new approach also reuse the buffers.
            p.reset();
            window.clear();
            for i in 0..30 {
                window.push(obs(i));
                p.step(&window, &mut out);
            }
        });
        assert_eq!(
            n, 0,
            "{method}, {count} goals: {n} allocations in 230 steps"
        );
        assert!(out.best.is_some(), "{method} predicted nothing");
    }
}
