//! The real-motion benchmark on the one LASA shape bundled in the repository (the full set is
//! run by the intent_study benchmark): cases are built, ids rotate, and the behaviour-aware
//! predictors beat the baselines on human handwriting.

use std::path::Path;

use shared_intent::eval::lasa::{run, LasaOptions};
use shared_intent::intent::{Method, PredictorConfig};

#[test]
fn angle_shape_cases_rotate_ids_and_sdd_beats_the_baselines() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa");
    let opts = LasaOptions {
        only: Some("Angle".into()),
        ..Default::default()
    };
    let rep = run(&dir, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rep.shapes.len(), 1);
    assert_eq!(rep.cases.len(), 3, "demos 4-6");
    let ids: Vec<usize> = rep.cases.iter().map(|c| c.true_goal).collect();
    assert_eq!(ids, vec![0, 1, 2]);
    assert!(
        rep.cases.iter().all(|c| c.samples > 100),
        "resampled to 50 Hz"
    );
    let m = |x| rep.mean(x).unwrap_or(f64::NAN);
    assert!(
        m(Method::Sdd) > m(Method::Memory) + 0.15,
        "sdd {} memory {}",
        m(Method::Sdd),
        m(Method::Memory)
    );
    assert!(m(Method::Sdd) > m(Method::Amnesic) + 0.15);
}

/// A variant is scored on the same cases as the main methods: the same method and config
/// as a main column gives that column's figure, and the likelihood predictor, which knows
/// where the demonstrations went, is right on this shape at least as often as SDD.
#[test]
fn variants_are_scored_on_the_same_cases() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa");
    let opts = LasaOptions {
        only: Some("Angle".into()),
        variants: vec![
            (Method::Sdd, PredictorConfig::default()),
            (Method::Likelihood, PredictorConfig::default()),
        ],
        ..Default::default()
    };
    let rep = run(&dir, &opts).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(rep.cases.len(), 3);
    for c in &rep.cases {
        let sdd = c.accuracy.iter().find(|a| a.0 == Method::Sdd).map(|a| a.1);
        let likelihood = c
            .accuracy
            .iter()
            .find(|a| a.0 == Method::Likelihood)
            .map(|a| a.1);
        assert_eq!(c.variants.len(), 2, "{}", c.demo);
        assert_eq!(Some(c.variants[0]), sdd, "demo {}", c.demo);
        assert_eq!(Some(c.variants[1]), likelihood, "demo {}", c.demo);
    }
    let mean = |i: usize| rep.cases.iter().map(|c| c.variants[i]).sum::<f64>() / 3.0;
    assert!(mean(1) >= mean(0), "likelihood {} sdd {}", mean(1), mean(0));
}
