//! Property tests with hostile input: NaN, infinities and absurd magnitudes in positions,
//! velocities, times and goals (intent_props.rs covers finite input). The predictors never
//! panic and always give a finite distribution; the blend, the blend service's step and the
//! inference service's step never emit a command or plan with a non-finite value or a speed
//! above the configured limit. The loaders never panic on any bytes, random or mutated
//! from the files in data/ and config/.

use crate::common;

use std::path::Path;

use common::two_component_gmr;
use glam::DVec3;
use ipc_types::{GoalSet, HandPose, Intent, MAX_GOALS, NONE};
use proptest::prelude::*;
use shared_intent::assist::{
    blend, clamp_speed, Arbitration, ArbitrationKind, AssistConfig, Prediction, MAX_SPEED_LIMIT,
};
use shared_intent::behavior::{parse_demos, seds_import, Model};
use shared_intent::intent::{
    build_predictor, MemoryCost, Method, Observation, Posterior, PredictorConfig, Window,
};
use shared_intent::services::blend_step::BlendStep;
use shared_intent::services::infer_step::InferStep;
use shared_intent::services::predictor::BuiltPredictor;
use shared_intent::services::source::parse_points;
use shared_intent::services::PipelineConfig;

const CASES: u32 = 256;

/// Mostly ordinary values, often the ones that break arithmetic.
fn hostile() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -2.0f64..2.0,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => prop_oneof![Just(1e300), Just(-1e300), Just(1e154), Just(f64::MAX), Just(f64::MIN)],
        1 => prop_oneof![Just(0.0), Just(-0.0), Just(1e-300), Just(f64::MIN_POSITIVE), Just(5e-324)],
        1 => any::<f64>(),
    ]
}

fn hostile3() -> impl Strategy<Value = DVec3> {
    (hostile(), hostile(), hostile()).prop_map(|(x, y, z)| DVec3::new(x, y, z))
}

fn check_posterior(out: &Posterior, goals: usize) -> Result<(), TestCaseError> {
    prop_assert_eq!(out.count, goals);
    prop_assert!(
        out.probabilities.iter().all(|p| p.is_finite() && *p >= 0.0),
        "probabilities {:?}",
        out.probabilities
    );
    if goals > 0 {
        let sum: f64 = out.probabilities[..goals].iter().sum();
        prop_assert!((sum - 1.0).abs() <= 1e-9, "sum {}", sum);
    }
    prop_assert!(out.confidence.is_finite() && (0.0..=1.0).contains(&out.confidence));
    if let Some(b) = out.best {
        prop_assert!(b < goals);
    }
    Ok(())
}

/// A valid predictor config with values at the edges of their ranges.
fn predictor_config() -> impl Strategy<Value = PredictorConfig> {
    (
        2usize..20,
        prop_oneof![Just(1e-300), Just(0.5), Just(1.0 - 1e-15), 1e-6f64..0.99],
        prop_oneof![Just(0.0), Just(1e-3), Just(1e3)],
        1usize..20,
        prop_oneof![
            Just(None),
            Just(Some(1e-9)),
            Just(Some(0.02)),
            Just(Some(1e3))
        ],
        prop_oneof![Just(0.0), Just(0.05)],
        any::<bool>(),
    )
        .prop_map(
            |(window, epsilon, min_speed, horizon, dt, tolerance, path)| {
                let mut c = PredictorConfig {
                    window,
                    epsilon,
                    ..Default::default()
                };
                c.sdd.min_speed = min_speed;
                c.spd.horizon = horizon;
                c.spd.dt = dt;
                c.spd.tolerance = tolerance;
                c.memory.cost = if path {
                    MemoryCost::PathLength
                } else {
                    MemoryCost::SquaredSteps
                };
                c
            },
        )
}

fn priors(n: usize) -> impl Strategy<Value = Option<Vec<f64>>> {
    prop_oneof![
        Just(None),
        prop::collection::vec(
            prop_oneof![Just(1e-300), Just(1e300), Just(f64::MAX), 1e-3f64..10.0],
            n
        )
        .prop_map(Some),
    ]
}

/// A valid assist config, including extreme speed limits.
fn assist_config() -> impl Strategy<Value = AssistConfig> {
    (
        0.0f64..=1.0,
        0.0f64..=1.0,
        0.0f64..=1.0,
        prop_oneof![
            Just(1e-300),
            Just(1e-6),
            Just(0.5),
            Just(1e6),
            Just(MAX_SPEED_LIMIT),
            1e-9f64..1e3
        ],
    )
        .prop_map(|(a, b, alpha_max, speed_limit)| AssistConfig {
            sigma_min: a.min(b),
            sigma_max: a.max(b),
            alpha_max,
            speed_limit,
            ..AssistConfig::default()
        })
}

fn check_velocity(v: DVec3, limit: f64, what: &str) -> Result<(), TestCaseError> {
    prop_assert!(v.is_finite(), "{} not finite: {:?}", what, v);
    prop_assert!(
        v.length() <= limit,
        "{} |{:?}| = {} > {}",
        what,
        v,
        v.length(),
        limit
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn predictors_stay_distributions_on_hostile_input(
        (goals, prior) in (1usize..=MAX_GOALS)
            .prop_flat_map(|n| (prop::collection::vec(hostile3(), n), priors(n))),
        path in prop::collection::vec((hostile3(), hostile3(), hostile()), 1..30),
        base in predictor_config(),
        reset_at in 0usize..40,
    ) {
        let cfg = PredictorConfig { priors: prior, ..base };
        prop_assert!(cfg.validate_for_goals(goals.len()).is_ok() || goals.len() < 2);
        for method in Method::ALL {
            let mut p = build_predictor(method, &cfg, two_component_gmr());
            p.set_goals(&goals);
            let mut w = Window::new(cfg.window);
            let mut out = Posterior::default();
            for (i, (position, velocity, time)) in path.iter().enumerate() {
                if i == reset_at {
                    p.reset();
                    w.clear();
                }
                w.push(Observation { seq: i as u64, time: *time, position: *position, velocity: *velocity });
                p.step(&w, &mut out);
                check_posterior(&out, goals.len())?;
            }
        }
    }

    #[test]
    fn predictors_survive_goal_changes_and_empty_goal_sets(
        sets in prop::collection::vec(prop::collection::vec(hostile3(), 0..=MAX_GOALS + 3), 1..4),
        path in prop::collection::vec((hostile3(), hostile3()), 1..15),
    ) {
        let cfg = PredictorConfig::default();
        for method in Method::ALL {
            let mut p = build_predictor(method, &cfg, two_component_gmr());
            let mut w = Window::new(cfg.window);
            let mut out = Posterior::default();
            for (s, goals) in sets.iter().enumerate() {
                p.set_goals(goals);
                for (i, (position, velocity)) in path.iter().enumerate() {
                    let t = (s * 100 + i) as f64 * 0.02;
                    w.push(Observation { seq: i as u64, time: t, position: *position, velocity: *velocity });
                    p.step(&w, &mut out);
                    check_posterior(&out, goals.len().min(MAX_GOALS))?;
                }
            }
        }
    }

    #[test]
    fn the_blend_is_finite_and_within_the_speed_limit(
        cfg in assist_config(),
        user in hostile3(),
        planned in hostile3(),
        confidence in hostile(),
    ) {
        prop_assert!(cfg.validate().is_ok());
        let b = blend(&cfg, user, planned, confidence);
        check_velocity(b.velocity, cfg.speed_limit, "u*")?;
        prop_assert!(b.alpha.is_finite() && (0.0..=cfg.alpha_max).contains(&b.alpha));
        check_velocity(clamp_speed(user, cfg.speed_limit), cfg.speed_limit, "clamp")?;
        let gmr = two_component_gmr();
        let p = shared_intent::assist::plan(&gmr, user, planned, &cfg);
        check_velocity(p, cfg.speed_limit, "plan")?;
        // Both arbitrations, over a few steps of state.
        for kind in [ArbitrationKind::Paper, ArbitrationKind::Agreement] {
            let mut a = Arbitration::new(AssistConfig { arbitration: kind, ..cfg });
            for dt in [0.02, 0.0, f64::NAN, 1e300] {
                let b = a.step(user, planned, Prediction::new(confidence, f64::INFINITY), dt);
                check_velocity(b.velocity, cfg.speed_limit, "arbitrated u*")?;
                prop_assert!(b.alpha.is_finite() && (0.0..=cfg.alpha_max).contains(&b.alpha));
                let shaped = a.shaped_plan(user, planned);
                prop_assert!(!shaped.is_finite() || shaped.length() <= cfg.speed_limit);
            }
        }
    }

    #[test]
    fn the_blend_step_never_emits_an_unsafe_command(
        cfg in assist_config(),
        goals in prop::collection::vec(hostile3(), 0..=MAX_GOALS),
        steps in prop::collection::vec(
            (any::<u64>(), any::<u64>(), hostile3(), hostile3(), hostile(), any::<u32>(), 0u8..4, any::<u64>()),
            1..30,
        ),
        period_ns in prop_oneof![Just(0u64), Just(1u64), Just(20_000_000u64), Just(u64::MAX)],
        max_age in prop_oneof![Just(1u64), Just(5_000_000u64), Just(u64::MAX)],
    ) {
        let mut b = BlendStep::new(cfg, max_age, period_ns);
        let positions: Vec<[f64; 3]> = goals.iter().map(|g| g.to_array()).collect();
        let set = GoalSet::from_positions(3, &positions).unwrap_or_default();
        b.set_goals(&set);
        for (i, (seq, stamp, position, planned, confidence, best, which, now)) in steps.into_iter().enumerate() {
            // Mostly well-ordered poses, sometimes arbitrary seq and stamps.
            let (seq, stamp_ns) = if which == 0 { (seq, stamp) } else { (i as u64 + 1, 1_000_000 * (i as u64 + 1)) };
            let pose = HandPose { seq, stamp_ns, position: position.to_array(), ..HandPose::default() };
            let pending = b.on_pose(&pose);
            check_velocity(pending.user_velocity, cfg.speed_limit, "u_T")?;
            let intent = Intent {
                seq: if which == 3 { seq.wrapping_add(1) } else { seq },
                stamp_ns,
                goal_set_version: if which == 2 { 4 } else { 3 },
                count: goals.len() as u32,
                best,
                confidence,
                planned_velocity: planned.to_array(),
                ..Intent::default()
            };
            let now_ns = if which == 0 { now } else { stamp_ns };
            for intent in [None, Some(&intent)] {
                let c = b.command(&pending, intent, now_ns);
                let v = DVec3::from_array(c.velocity);
                check_velocity(v, cfg.speed_limit, "command")?;
                prop_assert!(c.alpha.is_finite() && (0.0..=cfg.alpha_max).contains(&c.alpha));
                prop_assert!(c.user_velocity.iter().all(|x| x.is_finite()));
                prop_assert!(c.goal_id == NONE || (best as usize) < goals.len());
            }
        }
    }

    #[test]
    fn the_infer_step_plans_within_the_limit_and_stays_a_distribution(
        cfg in assist_config(),
        goals in prop::collection::vec(hostile3(), 0..=MAX_GOALS),
        poses in prop::collection::vec((hostile3(), 0u64..50_000_000, 1u64..3), 1..30),
        method in prop::sample::select(Method::ALL.to_vec()),
        window in 2usize..16,
    ) {
        let pcfg = PredictorConfig { window, ..Default::default() };
        let built = BuiltPredictor::new(method, &pcfg, two_component_gmr());
        let mut step = InferStep::new(built, two_component_gmr(), cfg, 20_000_000);
        let positions: Vec<[f64; 3]> = goals.iter().map(|g| g.to_array()).collect();
        let set = GoalSet::from_positions(1, &positions).unwrap_or_default();
        step.set_goals(&set);
        let (mut seq, mut stamp) = (0u64, 1_000_000_000u64);
        for (position, dt, dseq) in poses {
            seq += dseq;
            stamp += dt;
            let pose = HandPose { seq, stamp_ns: stamp, position: position.to_array(), ..HandPose::default() };
            step.observe(&pose);
            let i = step.infer(&pose, false);
            let n = i.count as usize;
            prop_assert!(n <= goals.len());
            prop_assert!(i.probabilities.iter().all(|p| p.is_finite() && *p >= 0.0));
            if n > 0 {
                let sum: f64 = i.probabilities[..n].iter().sum();
                prop_assert!((sum - 1.0).abs() <= 1e-9, "sum {}", sum);
            }
            prop_assert!(i.confidence.is_finite() && (0.0..=1.0).contains(&i.confidence));
            prop_assert!(i.best == NONE || (i.best as usize) < n);
            check_velocity(DVec3::from_array(i.planned_velocity), cfg.speed_limit, "p_T")?;
        }
    }
}

// ---- loaders: no panic on any bytes -------------------------------------------------------

fn repo_file(rel: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel))
        .unwrap_or_else(|e| panic!("{rel}: {e}"))
}

/// The first `lines` lines of a file, so that mutated copies stay small and fast to parse.
fn head(bytes: &[u8], lines: usize) -> Vec<u8> {
    let mut n = 0;
    let end = bytes
        .iter()
        .position(|&b| {
            n += usize::from(b == b'\n');
            n == lines
        })
        .map_or(bytes.len(), |i| i + 1);
    bytes[..end].to_vec()
}

/// Tokens that steer a mutated file past the parser into the validators.
const TOKENS: &[&str] = &[
    "NaN",
    "nan",
    "inf",
    "-inf",
    "1e999",
    "-1e999",
    "0",
    "-0",
    "-1",
    "1e-320",
    "1e308",
    "18446744073709551616",
    "\"",
    ",",
    "\n",
    "[",
    "]",
    "{",
    "}",
    "=",
    ":",
    "\"x\"",
    "null",
    "true",
    "#",
    "\u{feff}",
    "\r\n",
    " ",
    "9999999999",
];

#[derive(Debug, Clone)]
enum Mutation {
    Flip(usize, u8),
    Truncate(usize),
    Insert(usize, u8),
    Delete(usize, usize),
    Token(usize, usize),
    Duplicate(usize, usize),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        (any::<usize>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        any::<usize>().prop_map(Mutation::Truncate),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        (any::<usize>(), 1usize..16).prop_map(|(i, n)| Mutation::Delete(i, n)),
        (any::<usize>(), 0..TOKENS.len()).prop_map(|(i, t)| Mutation::Token(i, t)),
        (any::<usize>(), 1usize..64).prop_map(|(i, n)| Mutation::Duplicate(i, n)),
    ]
}

fn mutate(seed: &[u8], ms: &[Mutation]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for m in ms {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % (len + 1) };
        match *m {
            Mutation::Flip(i, bit) if !b.is_empty() => {
                let i = i % b.len();
                b[i] ^= 1 << bit;
            }
            Mutation::Truncate(i) => b.truncate(at(i, b.len())),
            Mutation::Insert(i, v) => b.insert(at(i, b.len()), v),
            Mutation::Delete(i, n) => {
                let i = at(i, b.len());
                let end = (i + n).min(b.len());
                b.drain(i..end);
            }
            Mutation::Token(i, t) => {
                // Replace the number (or word) at i with the token.
                let i = at(i, b.len());
                let end = i + b[i..]
                    .iter()
                    .position(|c| !(c.is_ascii_alphanumeric() || b".-+".contains(c)))
                    .unwrap_or(b.len() - i);
                b.splice(i..end, TOKENS[t].bytes());
            }
            Mutation::Duplicate(i, n) => {
                let i = at(i, b.len());
                let end = (i + n).min(b.len());
                let piece = b[i..end].to_vec();
                b.splice(i..i, piece);
            }
            Mutation::Flip(..) => {}
        }
    }
    b
}

/// Every loader on the same bytes; each must return (Ok or Err), never panic. An accepted
/// model must also evaluate to finite velocities.
fn load_all(bytes: &[u8]) -> Result<(), TestCaseError> {
    let origin = Path::new("fuzz.input");
    let text = String::from_utf8_lossy(bytes);
    if let Ok(set) = parse_demos(bytes, origin) {
        for d in &set.demos {
            prop_assert!(d.len() >= 3);
            prop_assert!(d.positions.iter().all(|p| p.is_finite()));
            prop_assert!(d.velocities.iter().all(|v| v.is_finite()));
        }
    }
    if let Ok(points) = parse_points(&text, origin) {
        prop_assert!(points.iter().flatten().all(|v| v.is_finite()));
    }
    let _ = PipelineConfig::from_toml(&text, origin);
    let _ = seds_import::parse_seds_text(&text);
    if let Ok(m) = seds_import::import_seds_text(&text, &seds_import::ImportOptions::default()) {
        // An import is accepted only as a model that is stable and evaluates finitely.
        if let Ok(model) = Model::new(m.params, Default::default(), Default::default()) {
            check_model(&model)?;
        }
    }
    if let Ok(m) = Model::from_json(&text, origin) {
        check_model(&m)?;
    }
    Ok(())
}

fn check_model(m: &Model) -> Result<(), TestCaseError> {
    for x in [
        DVec3::ZERO,
        DVec3::new(0.3, -0.2, 0.1),
        DVec3::splat(1e3),
        DVec3::splat(-1e6),
        DVec3::new(1e150, 0.0, 0.0),
    ] {
        let v = m.gmr().velocity(x);
        prop_assert!(v.is_finite(), "accepted model gives f̂({:?}) = {:?}", x, v);
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(CASES))]

    #[test]
    fn loaders_never_panic_on_random_bytes(bytes in prop::collection::vec(any::<u8>(), 0..2048)) {
        load_all(&bytes)?;
    }

    #[test]
    fn loaders_never_panic_on_random_text(
        text in "[ -~\n\t]{0,512}",
        bytes in prop::collection::vec(prop::sample::select(b"0123456789.,-+eE\n xyzdemotnaNinf[]{}=\":".to_vec()), 0..1024),
    ) {
        load_all(text.as_bytes())?;
        load_all(&bytes)?;
    }

    #[test]
    fn loaders_never_panic_on_mutated_model_files(ms in prop::collection::vec(mutation(), 1..6)) {
        load_all(&mutate(&repo_file("data/default/model.json"), &ms))?;
    }

    #[test]
    fn loaders_never_panic_on_mutated_demo_files(ms in prop::collection::vec(mutation(), 1..6)) {
        let seed = head(&repo_file("data/default/demos.csv"), 40);
        load_all(&mutate(&seed, &ms))?;
        let lasa = head(&repo_file("data/lasa/Angle.csv"), 40);
        load_all(&mutate(&lasa, &ms))?;
    }

    #[test]
    fn loaders_never_panic_on_mutated_point_files(ms in prop::collection::vec(mutation(), 1..6)) {
        load_all(&mutate(&repo_file("data/default/goals.csv"), &ms))?;
        load_all(&mutate(&head(&repo_file("data/default/traj.csv"), 40), &ms))?;
    }

    #[test]
    fn loaders_never_panic_on_mutated_configs(ms in prop::collection::vec(mutation(), 1..6)) {
        load_all(&mutate(&repo_file("config/pipeline.toml"), &ms))?;
    }

    #[test]
    fn loaders_never_panic_on_mutated_seds_exports(ms in prop::collection::vec(mutation(), 1..6)) {
        load_all(&mutate(&repo_file("data/seds/angle_SEDS_params.txt"), &ms))?;
    }

    /// Numbers of a valid model replaced by hostile values: refused, or accepted and finite.
    #[test]
    fn hand_edited_model_numbers_are_refused_or_safe(
        edits in prop::collection::vec((0usize..4, 0usize..5, 0usize..9, hostile()), 1..4),
    ) {
        let text = String::from_utf8_lossy(&repo_file("data/default/model.json")).into_owned();
        let mut v: serde_json::Value = serde_json::from_str(&text).map_err(|e| TestCaseError::fail(e.to_string()))?;
        for (field, k, j, x) in edits {
            let name = ["prior", "mu_x", "sigma_x", "a"][field];
            let c = &mut v["params"]["components"][k];
            let n = serde_json::Number::from_f64(x).map_or(serde_json::Value::Null, serde_json::Value::Number);
            if field == 0 { c[name] = n; } else if let Some(slot) = c[name].get_mut(j) { *slot = n; }
        }
        if let Ok(m) = Model::from_json(&v.to_string(), Path::new("m.json")) {
            check_model(&m)?;
        }
    }
}
