//! Property tests: any finite input, any configuration in range, and the predictors neither
//! panic nor produce a posterior that is not a finite distribution.

use crate::common;

use common::two_component_gmr;
use glam::DVec3;
use proptest::prelude::*;
use shared_intent::intent::{
    build_predictor, posterior::max_entropy, Method, Observation, Posterior, PredictorConfig,
    Window, MAX_GOALS,
};

fn vec3(r: f64) -> impl Strategy<Value = DVec3> {
    (-r..r, -r..r, -r..r).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn check(out: &Posterior, goals: usize) -> Result<(), TestCaseError> {
    prop_assert_eq!(out.count, goals);
    let sum: f64 = out.probabilities[..goals].iter().sum();
    prop_assert!(out.probabilities.iter().all(|p| p.is_finite() && *p >= 0.0));
    prop_assert!((sum - 1.0).abs() < 1e-9, "sum {}", sum);
    prop_assert!(out.confidence.is_finite() && (0.0..=1.0).contains(&out.confidence));
    if let Some(b) = out.best {
        prop_assert!(b < goals);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn predictors_never_panic_and_stay_distributions(
        goals in prop::collection::vec(vec3(2.0), 2..=MAX_GOALS),
        path in prop::collection::vec((vec3(2.0), vec3(5.0), 0.0001f64..0.1), 1..40),
        window in 2usize..25,
        horizon in 1usize..30,
        epsilon in 0.0001f64..0.9,
    ) {
        let mut cfg = PredictorConfig { window, epsilon, ..Default::default() };
        cfg.spd.horizon = horizon;
        prop_assert!(cfg.validate().is_ok());
        for method in Method::ALL {
            let mut p = build_predictor(method, &cfg, two_component_gmr());
            p.set_goals(&goals);
            let mut w = Window::new(window);
            let mut out = Posterior::default();
            let mut t = 0.0;
            for (i, (pos, vel, dt)) in path.iter().enumerate() {
                t += dt;
                w.push(Observation { seq: i as u64, time: t, position: *pos, velocity: *vel });
                p.step(&w, &mut out);
                check(&out, goals.len())?;
            }
        }
    }

    #[test]
    fn posterior_rule_is_a_distribution_for_any_costs(
        costs in prop::collection::vec(prop_oneof![0.0f64..1e6, Just(0.0), Just(f64::INFINITY), Just(f64::NAN)], 2..=MAX_GOALS),
        epsilon in 1e-9f64..0.999,
    ) {
        let priors = [1.0 / costs.len() as f64; MAX_GOALS];
        let mut out = Posterior::default();
        max_entropy(&costs, &priors, epsilon, &mut out);
        check(&out, costs.len())?;
    }
}
