//! The Rust SDD and SPD agree with the numpy reference written from the paper's equations
//! (bench/reference/reference.py): same costs and posteriors on the same model, goals and
//! window, to 1e-9 relative. One case through the reference's command-line interface, then
//! many windows (every full window of several paths) at goal counts from 1 to 16, a resting
//! hand (zero speed) and goals the hand heads for exactly (zero cost), through the
//! reference's functions; SPD with and without skipping the goals its bounds rule out. Needs a Python with numpy (`SHARED_INTENT_PYTHON`, else `python3`):
//! fails under CI without one, skips loudly elsewhere (tests/integration/common/peers.rs).

use crate::common;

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
    rust_posteriors(method, model, goals, obs, 0.0)
        .pop()
        .expect("at least one full window")
}

/// The posterior after each observation that completes a full window (N − 1, N, …), with
/// SPD skipping the goals below `skip_below` (0: every cost exact, as the reference has it).
fn rust_posteriors(
    method: Method,
    model: &Model,
    goals: &[DVec3],
    obs: &[Observation],
    skip_below: f64,
) -> Vec<Posterior> {
    let mut cfg = PredictorConfig {
        window: N,
        ..Default::default()
    };
    cfg.spd.skip_below = skip_below;
    cfg.spd.dt = Some(DT);
    cfg.spd.horizon = HORIZON;
    let mut p = build_predictor(method, &cfg, Arc::new(model.gmr().clone()));
    p.set_goals(goals);
    let mut window = Window::new(N);
    let mut post = Posterior::default();
    let mut out = Vec::new();
    for (i, o) in obs.iter().enumerate() {
        window.push(*o);
        p.step(&window, &mut post);
        if i + 1 >= N {
            out.push(post);
        }
    }
    out
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

/// Runs `python ARGS` with `job` as JSON on stdin and returns its JSON answer.
fn run_reference(
    python: &str,
    args: &[&std::ffi::OsStr],
    job: &serde_json::Value,
) -> serde_json::Value {
    let mut child = Command::new(python)
        .args(args)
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
    serde_json::from_slice(&out.stdout).expect("reference json")
}

/// Asserts that `post` agrees with numpy's `expected` (costs, posterior, confidence) for
/// every one of `goals` goals; `at` names the case in the messages.
fn assert_agrees(at: &str, post: &Posterior, expected: &serde_json::Value, goals: usize) {
    let costs = expected["costs"].as_array().expect("costs");
    let probs = expected["posterior"].as_array().expect("posterior");
    assert_eq!(costs.len(), goals, "{at}");
    for g in 0..goals {
        let (ec, ep) = (costs[g].as_f64().expect("c"), probs[g].as_f64().expect("p"));
        assert!(
            close(post.costs[g], ec),
            "{at}: cost of goal {g}: rust {} numpy {ec}",
            post.costs[g]
        );
        assert!(
            close(post.probabilities[g], ep),
            "{at}: P(goal {g}): rust {} numpy {ep}",
            post.probabilities[g]
        );
    }
    let ec = expected["confidence"].as_f64().expect("confidence");
    assert!(
        close(post.confidence, ec),
        "{at}: confidence: rust {} numpy {ec}",
        post.confidence
    );
}

/// Asserts that `post`, from a predictor that may skip goals below probability `skip`,
/// agrees with numpy's `expected`: each computed cost to 1e-9, each skipped goal (cost +∞)
/// one numpy gives at most `skip`, and every probability within `skip` (plus rounding).
/// Returns how many goals were skipped.
fn assert_within_skip(
    at: &str,
    post: &Posterior,
    expected: &serde_json::Value,
    goals: usize,
    skip: f64,
) -> usize {
    let costs = expected["costs"].as_array().expect("costs");
    let probs = expected["posterior"].as_array().expect("posterior");
    let mut skipped = 0;
    for g in 0..goals {
        let (ec, ep) = (costs[g].as_f64().expect("c"), probs[g].as_f64().expect("p"));
        if post.costs[g] == f64::INFINITY && ec.is_finite() {
            skipped += 1;
            assert!(
                ep <= skip,
                "{at}: goal {g} skipped, but numpy gives it P = {ep}"
            );
        } else {
            assert!(
                close(post.costs[g], ec),
                "{at}: cost of goal {g}: rust {} numpy {ec}",
                post.costs[g]
            );
        }
        let dp = (post.probabilities[g] - ep).abs();
        assert!(
            dp <= skip + 1e-9,
            "{at}: P(goal {g}): rust {} numpy {ep}",
            post.probabilities[g]
        );
    }
    skipped
}

#[test]
fn sdd_and_spd_match_the_numpy_reference() {
    let Some(python) = common::peers::python_with_numpy() else {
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
    let script = root.join("bench/reference/reference.py");
    let reference = run_reference(&python, &[script.as_os_str()], &job);

    for (method, key) in [(Method::Sdd, "sdd"), (Method::Spd, "spd")] {
        let post = rust_posterior(method, &model, &goals, &obs);
        assert_agrees(key, &post, &reference[key], goals.len());
        // The window is informative: the costs differ between goals.
        assert!(post.confidence > 0.0, "{key}: no preference at all");
    }
}

/// Runs the reference's own functions (`Gmr`, `sdd_costs`, `spd_costs`, `posterior`) on every
/// window of every case in one Python process.
const DRIVER: &str = r#"
import json, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import reference as r
out = []
for case in json.load(sys.stdin):
    f = r.Gmr(case["model"]["params"])
    d = f.dim
    goals = np.array(case["goals"], dtype=float)[:, :d]
    res = []
    for w in case["windows"]:
        pos = np.array(w["positions"], dtype=float)[:, :d]
        vel = np.array(w["velocities"], dtype=float)[:, :d]
        one = {}
        for name, costs in (
            ("sdd", r.sdd_costs(f, goals, pos, vel)),
            ("spd", r.spd_costs(f, goals, pos, case["dt"], case["horizon"])),
        ):
            p, conf = r.posterior(costs, case["epsilon"])
            one[name] = {"costs": costs.tolist(), "posterior": p.tolist(), "confidence": conf}
        res.append(one)
    out.append(res)
json.dump(out, sys.stdout)
"#;

/// A model, goals and a hand path; every full window of the path is compared.
struct Case {
    name: String,
    model_text: String,
    model: Model,
    goals: Vec<DVec3>,
    obs: Vec<Observation>,
}

/// `n` goals spread over a 0.6 m × 0.4 m patch, none at the same place.
fn spread_goals(n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let a = i as f64 * 2.399_963; // the golden angle: no two goals coincide
            let r = 0.08 + 0.22 * ((i as f64 + 0.5) / n as f64).sqrt();
            DVec3::new(r * a.cos(), r * a.sin() * 0.7, 0.1 * (i % 3) as f64)
        })
        .collect()
}

/// A path of `len` samples from `start` following the model towards `goal`, bent by an
/// oscillation of amplitude `wobble`; the hand rests (zero velocity, position held) for the
/// samples in `rest`.
fn path(
    model: &Model,
    start: DVec3,
    goal: DVec3,
    wobble: f64,
    len: usize,
    rest: std::ops::Range<usize>,
) -> Vec<Observation> {
    let mut x = start;
    (0..len)
        .map(|i| {
            let t = i as f64 * DT;
            let v = if rest.contains(&i) {
                DVec3::ZERO
            } else {
                model.gmr().velocity_towards(x, goal)
                    + DVec3::new(wobble * (3.0 * t).cos(), wobble * (5.0 * t).sin(), 0.02)
            };
            let o = Observation {
                seq: i as u64,
                time: t,
                position: x,
                velocity: v,
            };
            x += v * DT;
            o
        })
        .collect()
}

fn linear_model() -> (String, Model) {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = dir.path().join("linear.json");
    common::write_linear_model(&file);
    let text = std::fs::read_to_string(&file).expect("model file");
    let model = Model::from_json(&text, &file).expect("parse");
    (text, model)
}

fn cases() -> Vec<Case> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let default_text =
        std::fs::read_to_string(root.join("data/default/model.json")).expect("model");
    let default =
        || Model::from_json(&default_text, Path::new("data/default/model.json")).expect("parse");
    let mut out = Vec::new();
    for (k, n) in [1usize, 2, 3, 5, 8, 16].into_iter().enumerate() {
        let model = default();
        let goals = spread_goals(n);
        let start = DVec3::new(0.35 - 0.1 * k as f64, -0.45, 0.05);
        let obs = path(
            &model,
            start,
            goals[n / 2],
            0.05 + 0.02 * k as f64,
            30,
            0..0,
        );
        out.push(Case {
            name: format!("default model, {n} goals"),
            model_text: default_text.clone(),
            model,
            goals,
            obs,
        });
    }
    // A hand that moves, rests for longer than a window, and moves again: windows with some
    // and with only zero-speed samples.
    let model = default();
    let goals = spread_goals(4);
    let obs = path(
        &model,
        DVec3::new(0.3, -0.4, 0.0),
        goals[1],
        0.03,
        40,
        10..25,
    );
    out.push(Case {
        name: "default model, resting hand".into(),
        model_text: default_text.clone(),
        model,
        goals,
        obs,
    });
    // f̂(ξ) = −2ξ and a hand moving along the x axis towards two goals on it: both lie
    // exactly ahead, so each SDD term is |1 − 1| = 0 and the two share the mass.
    let (text, model) = linear_model();
    let obs = (0..24)
        .map(|i| Observation {
            seq: i,
            time: i as f64 * DT,
            position: DVec3::new(-0.2 + 0.004 * i as f64, 0.0, 0.0),
            velocity: DVec3::new(0.2, 0.0, 0.0),
        })
        .collect();
    out.push(Case {
        name: "linear model, two goals straight ahead".into(),
        model_text: text,
        model,
        goals: vec![
            DVec3::new(0.3, 0.0, 0.0),
            DVec3::new(0.5, 0.0, 0.0),
            DVec3::new(0.1, 0.2, 0.0),
        ],
        obs,
    });
    out
}

fn window_json(w: &[Observation]) -> serde_json::Value {
    let v3 = |v: DVec3| vec![v.x, v.y, v.z];
    serde_json::json!({
        "positions": w.iter().map(|o| v3(o.position)).collect::<Vec<_>>(),
        "velocities": w.iter().map(|o| v3(o.velocity)).collect::<Vec<_>>(),
    })
}

#[test]
fn every_window_at_every_goal_count_matches_the_numpy_reference() {
    let Some(python) = common::peers::python_with_numpy() else {
        return;
    };
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cases = cases();
    let jobs: Vec<serde_json::Value> = cases
        .iter()
        .map(|c| {
            serde_json::json!({
                "model": serde_json::from_str::<serde_json::Value>(&c.model_text).expect("json"),
                "goals": c.goals.iter().map(|g| vec![g.x, g.y, g.z]).collect::<Vec<_>>(),
                "windows": c.obs.windows(N).map(window_json).collect::<Vec<_>>(),
                "epsilon": 0.01,
                "dt": DT,
                "horizon": HORIZON,
            })
        })
        .collect();
    let dir = root.join("bench/reference");
    let reference = run_reference(
        &python,
        &["-c".as_ref(), DRIVER.as_ref(), dir.as_os_str()],
        &serde_json::Value::from(jobs),
    );

    let mut compared = 0;
    let mut skipped = 0;
    let mut resting_windows = 0;
    for (c, expected) in cases.iter().zip(reference.as_array().expect("cases")) {
        let expected = expected.as_array().expect("windows");
        for (method, key) in [(Method::Sdd, "sdd"), (Method::Spd, "spd")] {
            let posts = rust_posteriors(method, &c.model, &c.goals, &c.obs, 0.0);
            assert_eq!(posts.len(), expected.len(), "{}: windows", c.name);
            // The default SPD, which skips goals its bounds rule out.
            let skip = PredictorConfig::default().spd.skip_below;
            let skipping = rust_posteriors(method, &c.model, &c.goals, &c.obs, skip);
            for (w, (post, e)) in posts.iter().zip(expected).enumerate() {
                let at = format!("{}, {key}, window ending at sample {}", c.name, w + N - 1);
                assert_agrees(&at, post, &e[key], c.goals.len());
                skipped += assert_within_skip(&at, &skipping[w], &e[key], c.goals.len(), skip);
                compared += 1;
                let window = &c.obs[w..w + N];
                if window.iter().all(|o| o.velocity == DVec3::ZERO) {
                    resting_windows += 1;
                    if method == Method::Sdd {
                        // No direction anywhere: every term scores 1, the goals tie.
                        for g in 0..c.goals.len() {
                            assert_eq!(post.costs[g], N as f64, "{at}");
                        }
                        assert_eq!(post.confidence, 0.0, "{at}");
                    }
                }
            }
        }
        if c.name.starts_with("linear") {
            // The hand-computed values: zero cost for the two goals ahead, which share the
            // mass; the goal off the axis gets none (β = ∞ at C_min = 0).
            let post = rust_posterior(Method::Sdd, &c.model, &c.goals, &c.obs);
            assert_eq!(&post.costs[..2], &[0.0, 0.0], "{:?}", post.costs);
            assert!(post.costs[2] > 0.0);
            assert_eq!(&post.probabilities[..3], &[0.5, 0.5, 0.0]);
            assert_eq!(post.confidence, 0.0);
        }
    }
    assert!(resting_windows >= 2, "no all-resting window was compared");
    assert!(compared > 200, "{compared} windows compared");
    // The goal counts up to 16 and the zero-cost goals give the default SPD goals to skip
    // (64 of them, measured; the data are fixed).
    assert!(
        skipped >= 32,
        "only {skipped} goals skipped over {compared} windows"
    );
}
