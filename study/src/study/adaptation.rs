//! `study --adapt`: does online adaptation learn an operator's style as well as a recording
//! session would?
//!
//! Per operator profile and scene: the assistance starts from the embedded default model (the
//! cold start) and the operator makes practice reaches to the scene's goals in turn (their own
//! seed stream, never the evaluation trials), assisted by the `default` condition with the
//! model of the moment (or, as the control, under another condition: `none` practises
//! unassisted, so the learner sees what an offline recording would, and the difference between
//! the two curves is what learning from assisted motion changes). Each reach's observations —
//! where the robot was and the operator's command u, what the pipeline's infer sees — are cut
//! into approaches that end at a goal ([`ApproachCutter`]) and fed to the [`Adapter`], which
//! refits after every approach, exactly as `[infer] adapt` does in the pipeline (there on a
//! background thread). After 0, 1, 2, … approaches the model of the moment runs the evaluation
//! trials (the same setups as the study's) under `default`, paired with the same trials
//! unassisted; the reference is the model learned offline from [`OFFLINE_DEMOS`] unassisted
//! demonstrations ([`super::learn_operator_model`]), run on the same trials.

use std::sync::Arc;

use serde::Serialize;

use super::demos::reach_setup;
use super::report::{ConditionReport, Interval};
use super::scene::{mix, trial_setup, Scene, TrialSetup};
use super::trial::{run_trial, run_trial_observed, Arbiter, Observed};
use super::{learn_operator_model, parallel, Condition, StudyError, StudyOptions};
use crate::behavior::adapt::{AdaptOptions, Adapter, Approach, ApproachCutter};
use crate::behavior::{ComponentChoice, Gmr, Model};
use crate::operator::OperatorConfig;

/// The approaches after which the curve is measured.
pub const ADAPT_CHECKPOINTS: [usize; 8] = [0, 1, 2, 3, 4, 6, 8, 10];

/// Demonstrations of the offline reference model (the issue's "model learned offline from
/// 8 recorded demonstrations").
pub const OFFLINE_DEMOS: usize = 8;

/// Salt of the practice reaches' seeds: neither the trials' nor the demonstrations' streams.
const PRACTICE_SALT: u64 = 0xADA9_7000;

/// One point of the curve: the model after `approaches` on the evaluation trials.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptationRow {
    /// Approaches the model has learned from (for the offline row: its demonstrations).
    pub approaches: usize,
    /// Mean over trials of the fraction of steps whose best goal was the operator's.
    pub accuracy: f64,
    /// Effort and time over the same trials unassisted (paired, successful in both).
    pub effort_ratio: f64,
    pub time_ratio: f64,
    pub success_rate: f64,
    pub wrong_goal_rate: f64,
    /// Refits swapped in so far, and refits refused by the acceptance check.
    pub model_version: usize,
    pub refused: usize,
}

impl AdaptationRow {
    fn of(approaches: usize, r: &ConditionReport, version: usize, refused: usize) -> Self {
        Self {
            approaches,
            accuracy: r.prediction_accuracy.mean,
            effort_ratio: r.effort_ratio.mean,
            time_ratio: r.time_ratio.mean,
            success_rate: r.success_rate.mean,
            wrong_goal_rate: r.wrong_goal_rate.mean,
            model_version: version,
            refused,
        }
    }
}

/// The curve of one profile in one scene.
#[derive(Debug, Clone, Serialize)]
pub struct AdaptationCurve {
    pub profile: String,
    pub scene: String,
    /// The condition the practice reaches ran under (`default` but in the control).
    pub practice: Condition,
    /// Which repetition: its practice reaches and the offline model's demonstrations are
    /// drawn from streams of their own (the evaluation trials are the same in all).
    pub repeat: usize,
    pub trials: usize,
    /// The model learned offline from [`OFFLINE_DEMOS`] demonstrations.
    pub offline: AdaptationRow,
    pub rows: Vec<AdaptationRow>,
    /// Practice reaches made (some may not have ended at a goal).
    pub practice_reaches: usize,
    /// Median wall time of one refit, s.
    pub refit_median_s: f64,
}

/// The adapter's settings in the study: the pipeline's defaults with the study's learner
/// (its K bound and seed), so that adapted and offline models are learned alike.
pub fn study_adapt_options(opts: &StudyOptions) -> AdaptOptions {
    let mut a = AdaptOptions::default();
    a.learn.components = ComponentChoice::Auto {
        max: opts.max_components,
    };
    a.learn.seed = opts.seed;
    a
}

/// The embedded default model: the cold start.
fn cold_start() -> Result<Arc<Gmr>, StudyError> {
    let m = Model::from_json(
        shared_intent_core::DEFAULT_MODEL_JSON,
        std::path::Path::new("embedded model.json"),
    )?;
    Ok(Arc::new(m.gmr().clone()))
}

/// Runs `setups` under `condition` with `model`.
fn run_all(
    model: &Arc<Gmr>,
    condition: Condition,
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
    setups: &[TrialSetup],
) -> Vec<super::TrialResult> {
    let mut arb = Arbiter::new(condition, model, opts);
    setups
        .iter()
        .map(|s| run_trial(model, opts, profile, scene, s, &mut arb, false))
        .collect()
}

/// One practice reach under `condition` with `model`; the approaches its observations hold.
fn practice_reach(
    condition: Condition,
    model: &Arc<Gmr>,
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
    setup: &TrialSetup,
    adapt: &AdaptOptions,
) -> Vec<Approach> {
    let mut arb = Arbiter::new(condition, model, opts);
    let mut cutter = ApproachCutter::new(adapt);
    let mut found = Vec::new();
    let mut observe = |o: Observed| {
        found.extend(cutter.push(o.time, o.position, o.velocity, &scene.goals));
    };
    run_trial_observed(
        model,
        opts,
        profile,
        scene,
        setup,
        &mut arb,
        false,
        &mut observe,
    );
    found
}

/// Repetitions of every curve by default (`study --adapt --repeats`): one run of ten
/// approaches depends on which ten reaches the operator made, and the offline model on
/// which eight demonstrations it had. Measured on table-4 over 96 repetitions, the
/// difference at 10 approaches between the two has an SD of about 0.09 in the novice's
/// effort ratio and 0.06 in its accuracy from one repetition to the next, so the mean of
/// the 4 this used to take moved by ±0.1 between seeds, five times the bar's 0.02. A quick
/// look takes 8; BENCHMARKS.md's curve takes 96 (a 95 % interval of about ±0.02) and
/// shows the interval.
pub const ADAPT_REPEATS: usize = 8;

/// Per profile, the paired difference at `approaches` (adapted − offline, one value per
/// scene × repetition) of a measure, with its 95 % interval over those pairs.
pub fn difference_at(
    curves: &[AdaptationCurve],
    profile: &str,
    approaches: usize,
    measure: fn(&AdaptationRow) -> f64,
) -> Interval {
    let d: Vec<f64> = curves
        .iter()
        .filter(|c| c.profile == profile)
        .filter_map(|c| {
            let r = c.rows.iter().find(|r| r.approaches == approaches)?;
            Some(measure(r) - measure(&c.offline))
        })
        .collect();
    Interval::of_mean(&d)
}

/// The curve of `profile` in `scene`, measured at `checkpoints` (ascending), in repetition
/// `repeat`, the practice reaches under `practice`.
pub fn adaptation_curve(
    opts: &StudyOptions,
    profile: &OperatorConfig,
    scene: &Scene,
    checkpoints: &[usize],
    repeat: usize,
    practice: Condition,
) -> Result<AdaptationCurve, StudyError> {
    let setups: Vec<TrialSetup> = (0..opts.trials)
        .map(|i| trial_setup(scene, i, opts.seed, opts.change_probability))
        .collect();
    let none = run_all(
        &cold_start()?,
        Condition::None,
        opts,
        profile,
        scene,
        &setups,
    );
    let evaluate = |model: &Arc<Gmr>| {
        let results = run_all(model, Condition::Default, opts, profile, scene, &setups);
        ConditionReport::from_trials(&results, Some(&none))
    };
    let offline_opts = StudyOptions {
        demos: OFFLINE_DEMOS,
        seed: mix(opts.seed, repeat as u64),
        ..opts.clone()
    };
    let offline = learn_operator_model(&offline_opts, profile, scene)?;
    let offline_row = AdaptationRow::of(offline.demos, &evaluate(&offline.model), 0, 0);

    let adapt = study_adapt_options(opts);
    let mut adapter = Adapter::new(cold_start()?, adapt.clone())
        .map_err(|e| StudyError::Invalid(e.to_string()))?;
    let mut model = cold_start()?;
    let (mut version, mut refused, mut reaches) = (0, 0, 0);
    let mut refit_s = Vec::new();
    let mut rows = Vec::new();
    let last = checkpoints.last().copied().unwrap_or(0);
    // A reach that does not end at a goal teaches nothing; give up after five times as
    // many reaches as approaches wanted.
    let stream = mix(mix(opts.seed, PRACTICE_SALT), repeat as u64);
    for &want in checkpoints {
        while adapter.seen() < want && reaches < 5 * last.max(1) {
            let setup = reach_setup(scene, reaches, stream);
            reaches += 1;
            for a in practice_reach(practice, &model, opts, profile, scene, &setup, &adapt) {
                adapter.add(a);
                let started = std::time::Instant::now();
                match adapter.refit() {
                    Some(Ok(m)) => {
                        model = Arc::new(m.gmr().clone());
                        version += 1;
                    }
                    Some(Err(_)) => refused += 1,
                    None => {}
                }
                refit_s.push(started.elapsed().as_secs_f64());
            }
        }
        if adapter.seen() < want {
            return Err(StudyError::Invalid(format!(
                "operator {} in scene {}: only {} of {reaches} practice reaches gave an approach \
                 that ended at a goal (wanted {want})",
                profile.name,
                scene.name,
                adapter.seen()
            )));
        }
        rows.push(AdaptationRow::of(want, &evaluate(&model), version, refused));
    }
    refit_s.sort_by(f64::total_cmp);
    Ok(AdaptationCurve {
        profile: profile.name.clone(),
        scene: scene.name.clone(),
        practice,
        repeat,
        trials: opts.trials,
        offline: offline_row,
        rows,
        practice_reaches: reaches,
        refit_median_s: refit_s.get(refit_s.len() / 2).copied().unwrap_or(0.0),
    })
}

/// Every profile × scene × repetition's curve, in that order, over the study's worker
/// threads, the practice reaches under `practice`.
pub fn run_adaptation(
    opts: &StudyOptions,
    checkpoints: &[usize],
    repeats: usize,
    practice: Condition,
) -> Result<Vec<AdaptationCurve>, StudyError> {
    opts.validate()?;
    if checkpoints.is_empty() || checkpoints.windows(2).any(|w| w[1] <= w[0]) {
        return Err(StudyError::Invalid(format!(
            "adaptation checkpoints must ascend strictly, got {checkpoints:?}"
        )));
    }
    if let Some(s) = opts.scenes.iter().find(|s| !s.known_goal) {
        return Err(StudyError::Invalid(format!(
            "scene {}: adaptation learns from approaches that end at a goal, and its targets \
             are not among its goals",
            s.name
        )));
    }
    if repeats == 0 {
        return Err(StudyError::Invalid(
            "adaptation needs at least 1 repetition".into(),
        ));
    }
    let (ns, nr) = (opts.scenes.len(), repeats);
    let n = opts.profiles.len() * ns * nr;
    let curves = parallel(n, opts.threads, |j| {
        let (p, s, r) = (j / (ns * nr), (j / nr) % ns, j % nr);
        adaptation_curve(
            opts,
            &opts.profiles[p],
            &opts.scenes[s],
            checkpoints,
            r,
            practice,
        )
    });
    if curves.len() != n {
        return Err(StudyError::Invalid("a worker thread panicked".into()));
    }
    curves.into_iter().collect()
}

/// Per profile, the curve averaged over its scenes and repetitions (rows matched by
/// approaches), and the offline reference likewise: the summary `--adapt` prints and
/// BENCHMARKS.md shows.
pub fn mean_by_profile(curves: &[AdaptationCurve]) -> Vec<AdaptationCurve> {
    let mut out: Vec<AdaptationCurve> = Vec::new();
    for c in curves {
        if out.iter().any(|o| o.profile == c.profile) {
            continue;
        }
        let same: Vec<&AdaptationCurve> =
            curves.iter().filter(|o| o.profile == c.profile).collect();
        let n = same.len() as f64;
        let mean_row = |rows: Vec<&AdaptationRow>| {
            let m = |f: &dyn Fn(&AdaptationRow) -> f64| rows.iter().map(|r| f(r)).sum::<f64>() / n;
            AdaptationRow {
                approaches: rows[0].approaches,
                accuracy: m(&|r| r.accuracy),
                effort_ratio: m(&|r| r.effort_ratio),
                time_ratio: m(&|r| r.time_ratio),
                success_rate: m(&|r| r.success_rate),
                wrong_goal_rate: m(&|r| r.wrong_goal_rate),
                model_version: rows.iter().map(|r| r.model_version).sum(),
                refused: rows.iter().map(|r| r.refused).sum(),
            }
        };
        out.push(AdaptationCurve {
            profile: c.profile.clone(),
            practice: c.practice,
            scene: same
                .iter()
                .filter(|s| s.repeat == 0)
                .map(|s| s.scene.as_str())
                .collect::<Vec<_>>()
                .join(","),
            repeat: same.iter().map(|s| s.repeat + 1).max().unwrap_or(0),
            trials: c.trials,
            offline: mean_row(same.iter().map(|s| &s.offline).collect()),
            rows: (0..c.rows.len())
                .map(|i| mean_row(same.iter().map(|s| &s.rows[i]).collect()))
                .collect(),
            practice_reaches: same.iter().map(|s| s.practice_reaches).sum(),
            refit_median_s: same.iter().map(|s| s.refit_median_s).sum::<f64>() / n,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::scene;

    #[test]
    fn the_curve_starts_cold_and_learns_from_the_approaches_it_counts() {
        let opts = StudyOptions {
            trials: 6,
            profiles: vec![OperatorConfig::builtin("novice").unwrap()],
            scenes: vec![scene("two-bins").unwrap()],
            threads: 1,
            ..StudyOptions::default()
        };
        let curves = run_adaptation(&opts, &[0, 2], 1, Condition::Default).unwrap();
        assert_eq!(curves.len(), 1);
        let c = &curves[0];
        assert_eq!(c.rows.len(), 2);
        assert_eq!((c.rows[0].approaches, c.rows[0].model_version), (0, 0));
        // Two approaches kept, each refitted: swapped in or refused, never skipped.
        assert_eq!(c.rows[1].model_version + c.rows[1].refused, 2, "{c:?}");
        assert!(c.rows[1].model_version >= 1, "{c:?}");
        assert_eq!(c.offline.approaches, OFFLINE_DEMOS);
        for r in c.rows.iter().chain([&c.offline]) {
            assert!((0.0..=1.0).contains(&r.accuracy), "{r:?}");
            assert!(r.effort_ratio > 0.0 && r.time_ratio > 0.0, "{r:?}");
        }
        let m = mean_by_profile(&curves);
        assert_eq!(m[0].rows[1].accuracy, c.rows[1].accuracy);
        let d = difference_at(&curves, "novice", 2, |r| r.accuracy);
        assert_eq!((d.n, d.mean), (1, c.rows[1].accuracy - c.offline.accuracy));
        assert_eq!(difference_at(&curves, "expert", 2, |r| r.accuracy).n, 0);
    }

    #[test]
    fn unassisted_practice_changes_only_what_the_learner_sees() {
        let opts = StudyOptions {
            trials: 4,
            profiles: vec![OperatorConfig::builtin("novice").unwrap()],
            scenes: vec![scene("two-bins").unwrap()],
            threads: 1,
            ..StudyOptions::default()
        };
        let assisted = &run_adaptation(&opts, &[0, 2], 1, Condition::Default).unwrap()[0];
        let unassisted = &run_adaptation(&opts, &[0, 2], 1, Condition::None).unwrap()[0];
        assert_eq!(
            (assisted.practice, unassisted.practice),
            (Condition::Default, Condition::None)
        );
        // The cold start and the offline model are evaluated on the same trials either way.
        let same = |a: &AdaptationRow, b: &AdaptationRow| {
            (a.accuracy, a.effort_ratio, a.time_ratio) == (b.accuracy, b.effort_ratio, b.time_ratio)
        };
        assert!(same(&assisted.rows[0], &unassisted.rows[0]));
        assert!(same(&assisted.offline, &unassisted.offline));
        // Two approaches made with and without the assistance teach different models.
        assert!(
            !same(&assisted.rows[1], &unassisted.rows[1]),
            "{assisted:?}\n{unassisted:?}"
        );
    }

    #[test]
    fn bad_checkpoints_and_unknown_goal_scenes_are_refused() {
        let opts = StudyOptions {
            trials: 2,
            scenes: vec![scene("unknown-goal").unwrap()],
            ..StudyOptions::default()
        };
        let e = run_adaptation(&opts, &[0, 2], 1, Condition::Default).unwrap_err();
        assert!(e.to_string().contains("unknown-goal"), "{e}");
        let e =
            run_adaptation(&StudyOptions::default(), &[2, 2], 1, Condition::Default).unwrap_err();
        assert!(e.to_string().contains("ascend"), "{e}");
    }
}
