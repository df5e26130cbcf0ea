//! The search that chose `run`'s default assistance: the predictor and the arbitration's
//! settings, on the training scenes (two-bins, collinear, unintended-right) with the
//! `novice` operator only, on a seed the reported study does not use. Every other scene
//! (table-4, unknown-goal) and profile (expert, degraded) is held out: `shared-intent study`
//! reports them with the choice fixed.
//!
//! Criterion: among the candidates whose wrong-goal rate is at most 5 % and whose success is
//! at least the unassisted one on every training scene and on the clutter scene shelf-32,
//! and which on shelf-32 take at most [`CLUTTER_TIME_MAX`] × the unassisted time, the
//! smallest mean of the time and effort ratios (each trial against itself unassisted),
//! averaged over the training scenes. shelf-32 only constrains (issue 27: among crowded
//! goals the assistance must not pull until one goal stands out); it is one of the clutter
//! report's calibration scenes, and grid-32, grid-64, grid-128 and random-32 stay held out.
//! Why it was added: the search without it chose a lead of 3× the operator's speed that
//! pulled the novice to a wrong goal in 34 % of the held-out grid-32's trials (from 4 %);
//! the constraint was added after seeing that, so grid-32 is not untouched
//! (docs/design-notes.md). The time bound came next: the choice under the first rule took
//! the novice 1.5× as long on shelf-32 as unassisted (a robot led towards a neighbour 7 cm
//! off), which `lead_clearance` addresses. It prints every candidate and the choice, and says
//! whether the choice is the code's default (`AssistConfig::default`, `DEFAULT_METHOD`).
//!
//! ```sh
//! cargo run --release -p shared-intent-bench --bin study_search
//! ```

use anyhow::Context;
use clap::Parser;
use shared_intent::assist::{ArbitrationKind, AssistConfig};
use shared_intent::eval::operator::OperatorConfig;
use shared_intent::eval::study::{
    learn_models, run_study_with, scene, Condition, StudyOptions, TRAINING_SCENES,
};
use shared_intent::intent::{Method, PredictorConfig, DEFAULT_METHOD};

#[derive(Debug, Parser)]
struct Args {
    /// Trials per training scene.
    #[arg(long, default_value_t = 60)]
    trials: usize,
    /// The search's seed (the reported study runs seed 1).
    #[arg(long, default_value_t = 1001)]
    seed: u64,
    /// Print the candidates as JSON.
    #[arg(long)]
    json: bool,
    /// The likelihood's evidence weight β (`likelihood.evidence_weight`) the candidates
    /// run with [default: the code's].
    #[arg(long)]
    evidence_weight: Option<f64>,
}

/// One candidate and how it did.
#[derive(Debug, Clone, serde::Serialize)]
struct Row {
    method: &'static str,
    /// The likelihood's speed spread σ_s (`None`: off, and for SDD and SPD).
    speed_spread: Option<f64>,
    /// The likelihood's prior on "none of the goals" (`None`: off, and for SDD and SPD).
    none_prior: Option<f64>,
    arbitration: &'static str,
    alpha_max: f64,
    sigma_min: f64,
    sigma_max: f64,
    agreement_length_m: f64,
    angle_on_deg: f64,
    angle_off_deg: f64,
    fast_lateral: f64,
    approach_speed: f64,
    pace_ratio: f64,
    slow_speed: f64,
    fast_speed: f64,
    near_speed: f64,
    lead_ratio: f64,
    lead_clearance: f64,
    time_ratio: f64,
    effort_ratio: f64,
    success_gain_min: f64,
    wrong_goal_max: f64,
    /// The wrong-goal rate on the constraint scene (shelf-32).
    clutter_wrong_goal: f64,
    /// The time ratio on the constraint scene (shelf-32).
    clutter_time_ratio: f64,
    eligible: bool,
    score: f64,
}

/// The confidences at which α starts to rise and reaches α_max: the paper's 0.2–0.6, and
/// half of them for a posterior calibrated to be right as often as it says (the likelihood's
/// evidence weight), whose confidence is lower for the same evidence.
const SIGMAS: [(f64, f64); 2] = [(0.2, 0.6), (0.1, 0.3)];

/// Scenes that only constrain the choice (wrong-goal, success and time), not its score.
const CONSTRAINT_SCENES: [&str; 1] = ["shelf-32"];

/// The most time a candidate may add on a constraint scene: crowded goals may make the
/// assistance useless, never a hindrance beyond the noise of 60 trials.
const CLUTTER_TIME_MAX: f64 = 1.1;

/// The lead's clearances tried (`assist.lead_clearance`): always, and only where the
/// predicted goal's nearest neighbour is 15 cm or more away. The search's scenes cannot tell
/// apart the values between shelf-32's 7 cm and the training scenes' 30 cm and more; 15 cm is
/// their geometric middle, fixed before any held-out scene ran with it.
const LEAD_CLEARANCES: [f64; 2] = [0.0, 0.15];

/// Candidates the table lists by score before the best of each predictor × arbitration.
const SHOWN_BEST: usize = 6;

/// A predictor of the search: the method, and for the likelihood its speed spread
/// (`likelihood.speed_spread`) and its prior on "none of the goals"
/// (`likelihood.none_prior`).
#[derive(Debug, Clone, Copy)]
struct Predictor {
    method: Method,
    speed_spread: Option<f64>,
    none_prior: Option<f64>,
}

/// SDD, SPD, and the likelihood with and without its speed evidence and its "none" rival.
fn predictors() -> Vec<Predictor> {
    let plain = |method| Predictor {
        method,
        speed_spread: None,
        none_prior: None,
    };
    let mut out = vec![plain(Method::Sdd), plain(Method::Spd)];
    for speed_spread in [None, Some(0.5), Some(1.0)] {
        for none_prior in [None, Some(0.1)] {
            out.push(Predictor {
                method: Method::Likelihood,
                speed_spread,
                none_prior,
            });
        }
    }
    out
}

/// Every candidate: a predictor and an arbitration. The agreement grid keeps the settings
/// that were among the best of the previous search (slow–fast speeds 0.05–0.15, approach
/// speeds 0.03 and 0.06, pace ratios 1.5 and 3) and adds the lead and the near-goal bound of
/// the approach speed.
fn candidates() -> Vec<(Predictor, AssistConfig)> {
    let mut out = Vec::new();
    for predictor in predictors() {
        for alpha_max in [0.6, 0.8] {
            out.push((
                predictor,
                AssistConfig {
                    alpha_max,
                    ..AssistConfig::paper()
                },
            ));
            for length in [0.1, 0.2] {
                for (on, off) in [(35.0, 60.0), (45.0, 75.0)] {
                    for approach_speed in [0.03, 0.06] {
                        for pace_ratio in [1.5, 3.0] {
                            for (sigma_min, sigma_max) in SIGMAS {
                                for near_speed in [0.0, 0.1] {
                                    for lead_ratio in [1.0, 2.0, 3.0] {
                                        // (Without a lead the clearance changes nothing.)
                                        let clearances = if lead_ratio > 1.0 {
                                            &LEAD_CLEARANCES[..]
                                        } else {
                                            &LEAD_CLEARANCES[..1]
                                        };
                                        for &lead_clearance in clearances {
                                            out.push((
                                                predictor,
                                                AssistConfig {
                                                    arbitration: ArbitrationKind::Agreement,
                                                    alpha_max,
                                                    sigma_min,
                                                    sigma_max,
                                                    agreement_length_m: length,
                                                    angle_on: f64::to_radians(on),
                                                    angle_off: f64::to_radians(off),
                                                    fast_lateral: 0.0,
                                                    approach_speed,
                                                    pace_ratio,
                                                    slow_speed: 0.05,
                                                    fast_speed: 0.15,
                                                    near_speed,
                                                    lead_ratio,
                                                    lead_clearance,
                                                    ..AssistConfig::default()
                                                },
                                            ));
                                        }
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }
    out
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let started = std::time::Instant::now();
    let novice = OperatorConfig::builtin("novice")?;
    let mut base = StudyOptions {
        trials: args.trials,
        seed: args.seed,
        profiles: vec![novice],
        scenes: TRAINING_SCENES
            .iter()
            .chain(&CONSTRAINT_SCENES)
            .map(|s| scene(s))
            .collect::<Result<_, _>>()?,
        conditions: vec![Condition::None, Condition::Default],
        keep_paths: 0,
        ..StudyOptions::default()
    };
    if let Some(beta) = args.evidence_weight {
        base.predictor.likelihood.evidence_weight = beta;
        base.predictor.validate().context("--evidence-weight")?;
    }
    let models = learn_models(&base).context("learning the novice's models")?;
    let mut rows = Vec::new();
    for (predictor, assist) in candidates() {
        let mut opts = StudyOptions {
            default_method: predictor.method,
            default_assist: assist,
            ..base.clone()
        };
        opts.predictor.likelihood.speed_spread = predictor.speed_spread;
        opts.predictor.likelihood.none_prior = predictor.none_prior;
        let rep = run_study_with(&opts, &models, &|| {})?;
        let scenes = &rep.profiles[0].scenes;
        let mut t = 0.0;
        let mut e = 0.0;
        let mut gain = f64::INFINITY;
        let mut wrong: f64 = 0.0;
        let mut clutter_wrong: f64 = 0.0;
        let mut clutter_time: f64 = 0.0;
        let scored = TRAINING_SCENES.len() as f64;
        for s in scenes {
            let (Some(d), Some(n)) = (
                s.condition(Condition::Default),
                s.condition(Condition::None),
            ) else {
                anyhow::bail!("scene {} lacks a condition", s.name);
            };
            gain = gain.min(d.success_rate.mean - n.success_rate.mean);
            if CONSTRAINT_SCENES.contains(&s.name.as_str()) {
                clutter_wrong = clutter_wrong.max(d.wrong_goal_rate.mean);
                clutter_time = clutter_time.max(d.time_ratio.mean);
                continue;
            }
            t += d.time_ratio.mean / scored;
            e += d.effort_ratio.mean / scored;
            wrong = wrong.max(d.wrong_goal_rate.mean);
        }
        let eligible = wrong <= 0.05
            && clutter_wrong <= 0.05
            && clutter_time <= CLUTTER_TIME_MAX
            && gain >= 0.0;
        rows.push(Row {
            method: predictor.method.as_str(),
            speed_spread: predictor.speed_spread,
            none_prior: predictor.none_prior,
            arbitration: assist.arbitration.as_str(),
            alpha_max: assist.alpha_max,
            sigma_min: assist.sigma_min,
            sigma_max: assist.sigma_max,
            agreement_length_m: assist.agreement_length_m,
            angle_on_deg: assist.angle_on.to_degrees(),
            angle_off_deg: assist.angle_off.to_degrees(),
            fast_lateral: assist.fast_lateral,
            approach_speed: assist.approach_speed,
            pace_ratio: assist.pace_ratio,
            slow_speed: assist.slow_speed,
            fast_speed: assist.fast_speed,
            near_speed: assist.near_speed,
            lead_ratio: assist.lead_ratio,
            lead_clearance: assist.lead_clearance,
            time_ratio: t,
            effort_ratio: e,
            success_gain_min: gain,
            wrong_goal_max: wrong,
            clutter_wrong_goal: clutter_wrong,
            clutter_time_ratio: clutter_time,
            eligible,
            score: (t + e) / 2.0,
        });
    }
    let best = rows
        .iter()
        .filter(|r| r.eligible)
        .min_by(|a, b| a.score.total_cmp(&b.score))
        .cloned();
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(
                &serde_json::json!({ "candidates": rows, "chosen": best })
            )?
        );
    } else {
        println!(
            "| predictor | speed σ | none prior | arbitration | α_max | σ_min–σ_max | agreement m | angles ° | approach m/s | near m/s | pace ratio | lead | lead clearance m | time / none | effort / none | min success gain | max wrong-goal | shelf-32 wrong-goal | shelf-32 time / none | score |"
        );
        println!(
            "|---|---:|---:|---|---:|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        let mut sorted = rows.clone();
        sorted.sort_by(|a, b| a.score.total_cmp(&b.score));
        // The best SHOWN_BEST eligible (the choice first), then the best of every predictor ×
        // arbitration not among them, eligible or not (so the paper's arbitration and each
        // predictor keep a row); `--json` has them all.
        let mut shown: Vec<&Row> = sorted
            .iter()
            .filter(|r| r.eligible)
            .take(SHOWN_BEST)
            .collect();
        for r in &sorted {
            if !shown.iter().any(|s| {
                s.method == r.method
                    && s.speed_spread == r.speed_spread
                    && s.none_prior == r.none_prior
                    && s.arbitration == r.arbitration
            }) {
                shown.push(r);
            }
        }
        for r in shown {
            let dash = || "-".to_string();
            let (length, angles, approach, near, pace, lead, clearance) =
                if r.arbitration == "paper" {
                    (dash(), dash(), dash(), dash(), dash(), dash(), dash())
                } else {
                    (
                        format!("{}", r.agreement_length_m),
                        format!("{:.0}–{:.0}", r.angle_on_deg, r.angle_off_deg),
                        format!("{}", r.approach_speed),
                        if r.near_speed > 0.0 {
                            format!("{}", r.near_speed)
                        } else {
                            "everywhere".to_string()
                        },
                        if r.pace_ratio > 0.0 {
                            format!("{}", r.pace_ratio)
                        } else {
                            "none".to_string()
                        },
                        format!("{}", r.lead_ratio),
                        if r.lead_ratio > 1.0 {
                            format!("{}", r.lead_clearance)
                        } else {
                            dash()
                        },
                    )
                };
            let speed = r.speed_spread.map_or_else(dash, |s| format!("{s}"));
            let none = r.none_prior.map_or_else(dash, |s| format!("{s}"));
            println!(
                "| {} | {speed} | {none} | {} | {} | {}–{} | {length} | {angles} | {approach} | {near} | {pace} | {lead} | {clearance} | {:.3} | {:.3} | {:+.2} | {:.2} | {:.2} | {:.2} | {:.3}{} |",
                r.method,
                r.arbitration,
                r.alpha_max,
                r.sigma_min,
                r.sigma_max,
                r.time_ratio,
                r.effort_ratio,
                r.success_gain_min,
                r.wrong_goal_max,
                r.clutter_wrong_goal,
                r.clutter_time_ratio,
                r.score,
                if r.eligible { "" } else { " (not eligible)" }
            );
        }
    }
    if !args.json {
        println!(
            "\n{} candidates in all (`--json` lists every one); above, the best {SHOWN_BEST} eligible and the best of each predictor × arbitration.",
            rows.len()
        );
    }
    let d = AssistConfig::default();
    match &best {
        Some(b) => {
            let code = PredictorConfig::default().likelihood;
            let likelihood = DEFAULT_METHOD == Method::Likelihood;
            let is_default = b.method == DEFAULT_METHOD.as_str()
                && b.speed_spread == likelihood.then_some(code.speed_spread).flatten()
                && b.none_prior == likelihood.then_some(code.none_prior).flatten()
                && b.arbitration == d.arbitration.as_str()
                && b.alpha_max == d.alpha_max
                && b.sigma_min == d.sigma_min
                && b.sigma_max == d.sigma_max
                && (b.arbitration == "paper"
                    || (b.agreement_length_m == d.agreement_length_m
                        && b.fast_lateral == d.fast_lateral
                        && b.approach_speed == d.approach_speed
                        && b.pace_ratio == d.pace_ratio
                        && b.slow_speed == d.slow_speed
                        && b.fast_speed == d.fast_speed
                        && b.near_speed == d.near_speed
                        && b.lead_ratio == d.lead_ratio
                        && (b.lead_ratio == 1.0 || b.lead_clearance == d.lead_clearance)
                        && (b.angle_on_deg - d.angle_on.to_degrees()).abs() < 1e-9
                        && (b.angle_off_deg - d.angle_off.to_degrees()).abs() < 1e-9));
            eprintln!(
                "chosen: {} (speed σ {:?}, none prior {:?}) + {} (α_max {}, agreement over {} m, {:.0}–{:.0}°, near {} m/s, lead {} from {} m of clearance): score {:.3}; {}",
                b.method,
                b.speed_spread,
                b.none_prior,
                b.arbitration,
                b.alpha_max,
                b.agreement_length_m,
                b.angle_on_deg,
                b.angle_off_deg,
                b.near_speed,
                b.lead_ratio,
                b.lead_clearance,
                b.score,
                if is_default {
                    "this is the code's default"
                } else {
                    "NOT the code's default (AssistConfig::default, DEFAULT_METHOD)"
                }
            );
        }
        None => eprintln!("no candidate met the eligibility criterion"),
    }
    eprintln!(
        "{} candidates × {} training scenes and {} constraint scene × {} trials (novice, seed {}) in {:.1} s",
        rows.len(),
        TRAINING_SCENES.len(),
        CONSTRAINT_SCENES.len(),
        args.trials,
        args.seed,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}
