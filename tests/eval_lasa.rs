//! The real-motion benchmark on the one LASA shape bundled in the repository (the full set is
//! run by the intent_study benchmark): cases are built, ids rotate, and the behaviour-aware
//! predictors beat the baselines on human handwriting.

use std::path::Path;

use shared_intent::eval::lasa::{run, LasaOptions};
use shared_intent::intent::Method;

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
