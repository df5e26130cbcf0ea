//! `run --adapt` over real shared memory: the approaches a hand makes between two goals are
//! learned while the pipeline runs, each accepted model is swapped in and saved, and the run's
//! report says which model answered at the end and how many approaches it learned from.

use crate::common;

use std::process::{Command, Stdio};

use common::*;

const A: [f64; 3] = [0.3, 0.1, 0.05];
const B: [f64; 3] = [-0.25, 0.15, 0.0];
const RATE: f64 = 100.0;

#[test]
fn a_run_with_adapt_learns_the_approaches_and_swaps_in_checked_models() {
    let _pipeline = common::pipeline_lock();
    let dir = tmp();
    let (csv, rows) =
        shared_intent_testkit::reaches::reaches_csv([0.0, -0.3, 0.0], &[A, B], 6, RATE);
    std::fs::write(p(dir.path(), "poses.csv"), csv).expect("write reaches");
    write_goals(&p(dir.path(), "goals.csv"), &[A, B]);
    let saved = p(dir.path(), "models");
    let prefix = unique_prefix("adapt");
    let config = p(dir.path(), "adapt.toml");
    std::fs::write(
        &config,
        format!(
            "prefix = \"{prefix}\"\nrate_hz = {RATE}\n[infer]\nadapt = true\n[infer.adaptation]\nsave_dir = \"{}\"\n",
            saved.display()
        ),
    )
    .expect("config");
    let out = Command::new(EXE)
        .args(["run", "--json", "--duration"])
        .arg(format!("{}", rows as f64 / RATE))
        .arg("--config")
        .arg(&config)
        .arg("--csv")
        .arg(p(dir.path(), "poses.csv"))
        .arg("--goal-file")
        .arg(p(dir.path(), "goals.csv"))
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .output()
        .expect("run");
    let j = json_of(&out);
    let a = &j["adaptation"];
    let approaches = a["approaches"].as_u64().expect("adaptation in the report");
    let version = a["model_version"].as_u64().unwrap_or(0);
    // Six reaches, each ending at rest at a goal; the last one's refit may still be running
    // when the run ends, so at least five are learned from.
    assert!(approaches >= 5, "{a}");
    assert!(version >= 1, "no model swapped in: {a}");
    // A candidate may fail its check: a refit on a few approaches, whose cuts and velocities
    // follow the poses' capture stamps and so the machine's load (once in CI, 212 of 216
    // rollouts of the convergence grid reached the goal). Refused, it is never swapped in
    // (every saved model is checked below) and the report names the check; most are accepted.
    let refits = a["refits"].as_u64().unwrap_or(0);
    let refused = a["refused"].as_u64().unwrap_or(u64::MAX);
    assert!(
        2 * refused < refits,
        "{refused} of {refits} refits refused: {a}"
    );
    if refused > 0 {
        let why = a["first_refusal"].as_str().unwrap_or("");
        assert!(why.starts_with("refused: "), "{a}");
    }
    assert_eq!(a["dropped_observations"], 0, "{a}");
    assert!(refits >= version + refused, "{a}");
    // Inference went on while the refits ran, and infer recorded those steps on their own.
    let during = &a["inference_during_refits"];
    assert!(during["count"].as_u64().unwrap_or(0) > 0, "{a}");
    assert_eq!(
        during["budget_us"], j["stages"]["inference"]["budget_us"],
        "{a}"
    );
    // Every accepted model was saved, and each loads as a valid, provably stable model.
    for v in 1..=version {
        let file = saved.join(format!("model-v{v}.json"));
        let m = shared_intent::behavior::Model::load(&file)
            .unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(m.lyapunov_max_eig() < 0.0);
    }
    assert_eq!(j["lost"], 0);
    assert_eq!(j["commands_received"].as_u64(), Some(rows as u64));
}

#[test]
fn bad_adaptation_settings_are_refused_by_field() {
    let dir = tmp();
    let config = p(dir.path(), "bad.toml");
    std::fs::write(
        &config,
        "[infer]\nadapt = true\n[infer.adaptation]\nbuffer = 1\n",
    )
    .unwrap();
    let out = Command::new(EXE)
        .args(["run", "--print-config", "--config"])
        .arg(&config)
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("infer.adaptation.buffer"), "{err}");
}
