//! The paper's scenarios, built in-process: their shape, and the findings they exist to show
//! (on seed 1; the study reports all seeds).

use std::sync::Arc;

use shared_intent::eval::{build_scenario, evaluate, EvalOptions, ScenarioOptions, SCENARIOS};
use shared_intent::intent::Method;

#[test]
fn every_scenario_builds_with_a_stable_learned_model() {
    for name in SCENARIOS {
        let sc = build_scenario(name, &ScenarioOptions::default())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(sc.goals.goals.len(), 2, "{name}");
        assert!(
            sc.model.params.max_sym_eig() < 0.0,
            "{name}: unstable model"
        );
        assert!(sc.user.max_sym_eig() < 0.0, "{name}: unstable user DS");
        assert_eq!(sc.demos.len(), ScenarioOptions::default().demos);
        // Demonstrations end at their goal (the origin) within 2 mm.
        for d in &sc.demos {
            assert!(
                d.positions.last().is_some_and(|p| p.length() <= 0.0021),
                "{name}"
            );
        }
        assert!(sc.trajectories.iter().all(|t| t.len() > 40), "{name}");
    }
    assert!(build_scenario("nope", &ScenarioOptions::default()).is_err());
}

#[test]
fn memory_based_is_fooled_where_the_paper_says_and_sdd_is_not() {
    for name in ["collinear", "unintended-right"] {
        let sc =
            build_scenario(name, &ScenarioOptions::default()).unwrap_or_else(|e| panic!("{e}"));
        let e = evaluate(
            Arc::new(sc.model.gmr().clone()),
            &sc.goals,
            &sc.trajectories,
            &EvalOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let acc = |m| e.method(m).and_then(|r| r.accuracy).unwrap_or(f64::NAN);
        assert!(
            acc(Method::Memory) < 0.5,
            "{name}: memory {}",
            acc(Method::Memory)
        );
        assert!(acc(Method::Sdd) > 0.85, "{name}: sdd {}", acc(Method::Sdd));
        assert!(acc(Method::Spd) > 0.85, "{name}: spd {}", acc(Method::Spd));
    }
}
