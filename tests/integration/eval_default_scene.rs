//! The committed default scene (data/default/) is what `shared-intent scenario two-bins`
//! produces, and its model is learned again, stable and the same, from its demos.csv.

use std::path::Path;

use shared_intent::behavior::{learn, load_demos, Model};
use shared_intent::eval::{load_goals, load_trajectories, ScenarioOptions};

fn default_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/data/default"))
}

#[test]
fn model_regenerated_from_demos_is_stable_and_equal() {
    let dir = default_dir();
    let demos = load_demos(&dir.join("demos.csv")).unwrap_or_else(|e| panic!("{e}"));
    let committed = Model::load(&dir.join("model.json")).unwrap_or_else(|e| panic!("{e}"));
    let again = learn(
        &demos,
        &ScenarioOptions::default().learn_options(),
        &mut |_| {},
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        again.params.max_sym_eig() < 0.0,
        "unstable regenerated model"
    );
    assert_eq!(
        again.params.components.len(),
        committed.params.components.len()
    );
    for (a, b) in again
        .params
        .components
        .iter()
        .zip(&committed.params.components)
    {
        for (x, y) in a.a.iter().chain(&a.mu_x).zip(b.a.iter().chain(&b.mu_x)) {
            assert!((x - y).abs() <= 1e-6 * (1.0 + y.abs()), "{x} vs {y}");
        }
    }
}

#[test]
fn default_files_load_and_agree_in_dimension() {
    let dir = default_dir();
    let goals = load_goals(&dir.join("goals.csv")).unwrap_or_else(|e| panic!("{e}"));
    let trajs = load_trajectories(&dir.join("traj.csv"), &goals).unwrap_or_else(|e| panic!("{e}"));
    let model = Model::load(&dir.join("model.json")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(goals.dim, 3);
    assert_eq!(model.dim(), 3);
    assert_eq!(goals.goals.len(), 2);
    assert!(trajs.len() >= 8);
    // Every trajectory with a change of goal changes exactly once, at the paper's step 40.
    for t in trajs.iter().filter(|t| !t.changes().is_empty()) {
        assert_eq!(t.changes(), vec![40], "{}", t.id);
    }
}
