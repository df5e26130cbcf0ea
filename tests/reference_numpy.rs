//! The Rust SDD and SPD agree with the numpy reference written from the paper's equations
//! (bench/reference/reference.py): same costs and posteriors on the same model, goals and
//! window, to 1e-9 relative. Skips, saying so, where no Python with numpy is available
//! (`SHARED_INTENT_PYTHON`, else `python3`).

use std::io::Write;
use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Arc;

use glam::DVec3;
use shared_intent::behavior::Model;
use shared_intent::intent::{
    build_predictor, Method, Observation, Posterior, PredictorConfig, Window,
};

const N: usize = 12;
const DT: f64 = 0.02;
const HORIZON: usize = 10;

fn python_with_numpy() -> Option<String> {
    let py = std::env::var("SHARED_INTENT_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&py)
        .args(["-c", "import numpy"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    ok.then_some(py)
}

/// A hand path that follows neither goal's model path exactly: the model's own approach to
/// goal 0, bent sideways by a slow oscillation.
fn observations(model: &Model, goal: DVec3) -> Vec<Observation> {
    let start = DVec3::new(0.35, -0.45, 0.05);
    let mut x = start;
    let mut out = Vec::new();
    for i in 0..30 {
        let t = i as f64 * DT;
        let v =
            model.gmr().velocity_towards(x, goal) + DVec3::new(0.05 * (3.0 * t).cos(), 0.0, 0.02);
        out.push(Observation {
            seq: i as u64,
            time: t,
            position: x,
            velocity: v,
        });
        x += v * DT;
    }
    out
}

fn rust_posterior(
    method: Method,
    model: &Model,
    goals: &[DVec3],
    obs: &[Observation],
) -> Posterior {
    let mut cfg = PredictorConfig {
        window: N,
        ..Default::default()
    };
    cfg.spd.dt = Some(DT);
    cfg.spd.horizon = HORIZON;
    let mut p = build_predictor(method, &cfg, Arc::new(model.gmr().clone()));
    p.set_goals(goals);
    let mut window = Window::new(N);
    let mut post = Posterior::default();
    for o in obs {
        window.push(*o);
        p.step(&window, &mut post);
    }
    post
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn sdd_and_spd_match_the_numpy_reference() {
    let Some(python) = python_with_numpy() else {
        eprintln!("skipped: no Python with numpy (set SHARED_INTENT_PYTHON)");
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model_text = std::fs::read_to_string(root.join("data/default/model.json")).expect("model");
    let model = Model::from_json(&model_text, Path::new("data/default/model.json")).expect("parse");
    let goals = [
        DVec3::new(0.2, 0.0, 0.1),
        DVec3::new(-0.2, 0.0, 0.1),
        DVec3::new(0.0, 0.15, 0.1),
        DVec3::new(0.3, -0.2, 0.0),
    ];
    let obs = observations(&model, goals[0]);
    let window = &obs[obs.len() - N..];
    let v3 = |v: DVec3| vec![v.x, v.y, v.z];
    let job = serde_json::json!({
        "model": serde_json::from_str::<serde_json::Value>(&model_text).expect("json"),
        "goals": goals.iter().map(|g| v3(*g)).collect::<Vec<_>>(),
        "window": {
            "positions": window.iter().map(|o| v3(o.position)).collect::<Vec<_>>(),
            "velocities": window.iter().map(|o| v3(o.velocity)).collect::<Vec<_>>(),
        },
        "epsilon": 0.01,
        "spd": {"dt": DT, "horizon": HORIZON},
    });
    let mut child = Command::new(&python)
        .arg(root.join("bench/reference/reference.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .spawn()
        .expect("start the reference");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(job.to_string().as_bytes())
        .expect("write job");
    let out = child.wait_with_output().expect("reference output");
    assert!(out.status.success(), "reference failed");
    let reference: serde_json::Value = serde_json::from_slice(&out.stdout).expect("reference json");

    for (method, key) in [(Method::Sdd, "sdd"), (Method::Spd, "spd")] {
        let post = rust_posterior(method, &model, &goals, &obs);
        let costs = reference[key]["costs"].as_array().expect("costs");
        let probs = reference[key]["posterior"].as_array().expect("posterior");
        for g in 0..goals.len() {
            let (c, p) = (
                costs[g].as_f64().expect("cost"),
                probs[g].as_f64().expect("p"),
            );
            assert!(
                close(post.costs[g], c),
                "{key} cost of goal {g}: rust {} numpy {c}",
                post.costs[g]
            );
            assert!(
                close(post.probabilities[g], p),
                "{key} P(goal {g}): rust {} numpy {p}",
                post.probabilities[g]
            );
        }
        let conf = reference[key]["confidence"].as_f64().expect("confidence");
        assert!(
            close(post.confidence, conf),
            "{key} confidence: rust {} numpy {conf}",
            post.confidence
        );
        // The window is informative: the costs differ between goals.
        assert!(post.confidence > 0.0, "{key}: no preference at all");
    }
}
