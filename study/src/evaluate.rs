//! Runs goal predictors over trajectories exactly as the pipeline would (one observation at a
//! time into the window, one step each) and scores them.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::data::{GoalSet, Trajectory};
use super::metrics::{lags, windows_after_changes, LagStats, StepStats, StepTimer, FOLLOW_STEPS};
use super::EvalError;
use crate::behavior::Gmr;
use crate::intent::{
    build_predictor, Method, Observation, Posterior, PredictorConfig, Window, MAX_GOALS,
};

/// A confidence at or below this is a tie (equal costs up to rounding): no prediction.
pub const TIE_CONFIDENCE: f64 = 1e-9;

/// What to evaluate.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    pub methods: Vec<Method>,
    pub config: PredictorConfig,
    /// Keep every posterior, for plots (memory grows with the data).
    pub keep_series: bool,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            methods: Method::ALL.to_vec(),
            config: PredictorConfig::default(),
            keep_series: false,
        }
    }
}

/// One trajectory's score under one method.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrajectoryScore {
    pub id: String,
    /// Samples scored: those from the N-th on.
    pub scored: usize,
    pub correct: usize,
    /// Lag after each change of goal, `None` = never followed.
    pub lags: Vec<Option<usize>>,
    /// P(G) per sample (only with `keep_series`).
    #[serde(skip)]
    pub probabilities: Vec<[f64; MAX_GOALS]>,
}

/// One method over all trajectories.
#[derive(Debug, Clone, Serialize)]
pub struct MethodReport {
    pub method: Method,
    /// Correct / scored over all trajectories; `None` when nothing could be scored.
    pub accuracy: Option<f64>,
    pub scored: usize,
    pub correct: usize,
    pub lag: LagStats,
    pub step_us: StepStats,
    pub trajectories: Vec<TrajectoryScore>,
}

/// The whole evaluation.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluation {
    pub window: usize,
    pub samples: usize,
    /// Trajectories shorter than the window: no full window, so no sample of theirs is scored.
    pub short_trajectories: Vec<String>,
    pub methods: Vec<MethodReport>,
}

impl Evaluation {
    pub fn method(&self, m: Method) -> Option<&MethodReport> {
        self.methods.iter().find(|r| r.method == m)
    }
}

/// Evaluates `opts.methods` on `trajectories` among `goals` with the behaviour model `gmr`.
/// Refuses a config that does not fit the goal set and a model of another dimension.
pub fn evaluate(
    gmr: Arc<Gmr>,
    goals: &GoalSet,
    trajectories: &[Trajectory],
    opts: &EvalOptions,
) -> Result<Evaluation, EvalError> {
    opts.config.validate_for_goals(goals.goals.len())?;
    if gmr.dim() != goals.dim {
        return Err(EvalError::Dimension {
            what: format!(
                "the model is {}-D but the goals are {}-D",
                gmr.dim(),
                goals.dim
            ),
        });
    }
    let n = opts.config.window;
    let positions = goals.positions();
    let short_trajectories = trajectories
        .iter()
        .filter(|t| t.len() < n)
        .map(|t| t.id.clone())
        .collect();
    let mut methods = Vec::new();
    for &method in &opts.methods {
        let mut predictor = build_predictor(method, &opts.config, gmr.clone());
        predictor.set_goals(&positions);
        let mut window = Window::new(n);
        let mut post = Posterior::default();
        let mut timer = StepTimer::new();
        let mut scores = Vec::with_capacity(trajectories.len());
        let mut all_lags = Vec::new();
        let mut available = Vec::new();
        for tr in trajectories {
            predictor.reset();
            window.clear();
            let mut predicted = Vec::with_capacity(tr.len());
            let mut probabilities = Vec::new();
            let mut scored = 0;
            let mut correct = 0;
            for i in 0..tr.len() {
                window.push(Observation {
                    seq: i as u64,
                    time: tr.times[i],
                    position: tr.positions[i],
                    velocity: tr.velocity(i),
                });
                let t0 = Instant::now();
                predictor.step(&window, &mut post);
                timer.record(t0.elapsed().as_nanos() as u64);
                // A tie predicts nothing: ties must never score.
                let p = post.best.filter(|_| post.confidence > TIE_CONFIDENCE);
                predicted.push(p);
                if i + 1 >= n {
                    scored += 1;
                    correct += usize::from(p == Some(tr.goals[i]));
                }
                if opts.keep_series {
                    probabilities.push(post.probabilities);
                }
            }
            let l = lags(&tr.goals, &predicted, FOLLOW_STEPS);
            all_lags.extend_from_slice(&l);
            available.extend(windows_after_changes(&tr.goals));
            scores.push(TrajectoryScore {
                id: tr.id.clone(),
                scored,
                correct,
                lags: l,
                probabilities,
            });
        }
        let scored: usize = scores.iter().map(|s| s.scored).sum();
        let correct: usize = scores.iter().map(|s| s.correct).sum();
        methods.push(MethodReport {
            method,
            accuracy: (scored > 0).then(|| correct as f64 / scored as f64),
            scored,
            correct,
            lag: LagStats::from_lags_censored(&all_lags, &available),
            step_us: timer.stats(),
            trajectories: scores,
        });
    }
    Ok(Evaluation {
        window: n,
        samples: trajectories.iter().map(Trajectory::len).sum(),
        short_trajectories,
        methods,
    })
}

/// The JSON contract of `shared-intent eval --json`:
/// `{"methods": {"sdd": {"accuracy", "lag": {"mean", "median", "max", "never"}, "step_us": {"mean", "p99"}}, …}}`
/// plus the counts that explain the figures.
pub fn to_json(e: &Evaluation) -> serde_json::Value {
    let mut methods = serde_json::Map::new();
    for r in &e.methods {
        methods.insert(
            r.method.to_string(),
            serde_json::json!({
                "accuracy": r.accuracy,
                "scored": r.scored,
                "correct": r.correct,
                "lag": {
                    "mean": r.lag.mean,
                    "median": r.lag.median,
                    "max": r.lag.max,
                    "never": r.lag.never,
                    "changes": r.lag.changes,
                    "mean_censored": r.lag.mean_censored,
                },
                "step_us": {"mean": r.step_us.mean, "p99": r.step_us.p99},
                "trajectories": r.trajectories.iter().map(|t| serde_json::json!({
                    "id": t.id, "scored": t.scored, "correct": t.correct, "lags": t.lags,
                })).collect::<Vec<_>>(),
            }),
        );
    }
    serde_json::json!({
        "window": e.window,
        "samples": e.samples,
        "short_trajectories": e.short_trajectories,
        "methods": methods,
    })
}
