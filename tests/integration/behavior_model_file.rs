//! Model files: round trip, and a clear error for each kind of bad file; unstable parameters
//! never become a model.

use std::path::Path;

use glam::DVec3;
use shared_intent::behavior::{
    BehaviorError, Component, Model, Preprocessing, SedsParams, TrainingReport,
};

fn params() -> SedsParams {
    SedsParams {
        dim: 2,
        components: vec![
            Component {
                prior: 0.4,
                mu_x: vec![-10.0, 2.0],
                sigma_x: vec![9.0, 1.0, 1.0, 4.0],
                a: vec![-1.0, 0.5, -0.5, -2.0],
            },
            Component {
                prior: 0.6,
                mu_x: vec![-30.0, -5.0],
                sigma_x: vec![25.0, 0.0, 0.0, 16.0],
                a: vec![-0.8, 1.0, -1.0, -0.8],
            },
        ],
    }
}

fn model() -> Model {
    Model::new(
        params(),
        Preprocessing::default(),
        TrainingReport::default(),
    )
    .unwrap()
}

#[test]
fn save_and_load_round_trip() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.json");
    let m = model();
    m.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.params, m.params);
    assert_eq!(back.preprocessing, m.preprocessing);
    let x = DVec3::new(-12.0, 3.0, 0.0);
    assert_eq!(back.gmr().velocity(x), m.gmr().velocity(x));
}

#[test]
fn unstable_parameters_are_refused() {
    let mut p = params();
    p.components[1].a = vec![0.1, 0.0, 0.0, -1.0];
    let e = Model::new(p, Preprocessing::default(), TrainingReport::default()).unwrap_err();
    assert!(matches!(e, BehaviorError::Unstable { .. }), "{e}");
}

#[test]
fn bad_files_say_what_is_wrong() {
    let text = model().to_json();
    let origin = Path::new("m.json");
    let truncated = &text[..text.len() / 2];
    assert!(matches!(
        Model::from_json(truncated, origin),
        Err(BehaviorError::ModelTruncated { .. })
    ));
    let corrupt = text.replacen("\"dim\"", "\"dim\" 2 ,", 1);
    assert!(matches!(
        Model::from_json(&corrupt, origin),
        Err(BehaviorError::ModelCorrupt { .. })
    ));
    let wrong_version = text.replacen("\"version\": 1", "\"version\": 99", 1);
    let e = Model::from_json(&wrong_version, origin).unwrap_err();
    assert!(
        matches!(
            e,
            BehaviorError::ModelWrongVersion {
                found: Some(99),
                ..
            }
        ),
        "{e}"
    );
    let not_model = text.replacen("shared-intent-model", "something-else", 1);
    assert!(matches!(
        Model::from_json(&not_model, origin),
        Err(BehaviorError::ModelNotAModel { .. })
    ));
    let bad_field = text.replacen("\"prior\": 0.4", "\"prior\": -0.4", 1);
    let e = Model::from_json(&bad_field, origin).unwrap_err();
    assert!(e.to_string().contains("components[0].prior"), "{e}");
}

/// The training ė travels with the file into the evaluator the predictors get (the
/// likelihood predictor fits its mixture to it); a file without it, or with a value that is
/// no direction error, gives none.
#[test]
fn the_training_direction_error_reaches_the_evaluator() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.json");
    let training = TrainingReport {
        train_edot: Some(0.04),
        ..TrainingReport::default()
    };
    let m = Model::new(params(), Preprocessing::default(), training).unwrap();
    assert_eq!(m.gmr().train_edot(), Some(0.04));
    m.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    assert_eq!(back.training.train_edot, Some(0.04));
    assert_eq!(back.gmr().train_edot(), Some(0.04));
    assert_eq!(model().gmr().train_edot(), None);
    for bad in [-0.1, 2.5, f64::NAN] {
        let training = TrainingReport {
            train_edot: Some(bad),
            ..TrainingReport::default()
        };
        let m = Model::new(params(), Preprocessing::default(), training).unwrap();
        assert_eq!(m.gmr().train_edot(), None, "{bad}");
    }
    // The embedded default model records it.
    let default = Model::from_json(
        shared_intent_core::DEFAULT_MODEL_JSON,
        Path::new("model.json"),
    )
    .unwrap();
    let edot = default.gmr().train_edot().unwrap_or(f64::NAN);
    assert!(edot > 0.0 && edot < 0.1, "{edot}");
}
