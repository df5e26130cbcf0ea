//! The real-motion benchmark: LASA handwriting demonstrations (human motion) turned into goal
//! prediction cases. For each single-pattern shape a model is learned from demos 0-3 (the
//! SEDS protocol: every 2nd sample, K by BIC, MSE); demos 4-6, resampled to 50 Hz, end at
//! the true goal among two distractors placed where the simple predictors are fooled: one
//! beside the path the hand passes close by (nearest-goal is fooled there), one along the
//! initial heading (a straight-line, memory-based predictor is fooled). The id of the true
//! goal rotates over the cases, so a predictor that favours an index cannot score by ties.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;
use serde::Serialize;

use super::data::{Goal, GoalSet, Trajectory};
use super::evaluate::{evaluate, EvalOptions};
use super::EvalError;
use crate::behavior::{
    learn, learn_lpv, load_demos, ComponentChoice, DemoSet, Demonstration, LearnOptions, Learner,
    LpvTuning, Model,
};
use crate::intent::{Method, PredictorConfig};

/// The largest K of the LASA intent benchmark's models: its protocol, with which its
/// published accuracies were measured (`intent_learners`), kept apart from learning's
/// default ([`crate::behavior::DEFAULT_MAX_COMPONENTS`], the SEDS protocol's 15) so that
/// changing one does not silently move the other's figures.
pub const INTENT_PROTOCOL_MAX_COMPONENTS: usize = 10;

/// Options of the benchmark.
#[derive(Debug, Clone)]
pub struct LasaOptions {
    pub eval: EvalOptions,
    /// Sample rate the test demonstrations are resampled to (the paper's 50 Hz).
    pub rate_hz: f64,
    /// Largest K for BIC.
    pub max_components: usize,
    /// Only shapes whose name contains one of these (comma-separated).
    pub only: Option<String>,
    /// Write each case's figures (scene and posteriors) into this directory.
    pub plot_dir: Option<PathBuf>,
    /// The learner of the shapes' models (its default settings).
    pub learner: Learner,
    /// Further (method, config) pairs run on every case besides `eval`: the candidate
    /// settings a benchmark chooses among by cross-validation, scored on the same models
    /// (learning is most of the run). Their accuracies go to [`LasaCase::variants`].
    pub variants: Vec<(Method, PredictorConfig)>,
}

impl Default for LasaOptions {
    fn default() -> Self {
        Self {
            eval: EvalOptions::default(),
            rate_hz: 50.0,
            max_components: INTENT_PROTOCOL_MAX_COMPONENTS,
            only: None,
            plot_dir: None,
            learner: Learner::Seds,
            variants: Vec::new(),
        }
    }
}

/// One test demonstration's score per method.
#[derive(Debug, Clone, Serialize)]
pub struct LasaCase {
    pub shape: String,
    pub demo: usize,
    /// Index of the true goal in the case's goal set.
    pub true_goal: usize,
    pub samples: usize,
    /// (method, accuracy) in the order of the options' methods.
    pub accuracy: Vec<(Method, f64)>,
    /// The accuracy of each of the options' `variants`, in their order.
    pub variants: Vec<f64>,
}

/// The whole benchmark.
#[derive(Debug, Clone, Serialize)]
pub struct LasaReport {
    pub shapes: Vec<(String, usize)>,
    pub cases: Vec<LasaCase>,
}

impl LasaReport {
    /// Mean over cases of a method's accuracy.
    pub fn mean(&self, m: Method) -> Option<f64> {
        let v: Vec<f64> = self
            .cases
            .iter()
            .filter_map(|c| c.accuracy.iter().find(|a| a.0 == m).map(|a| a.1))
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// The LASA files of single-pattern shapes in `dir` (the `Multi_Models_*` files mix shapes).
pub fn single_pattern_files(dir: &Path) -> Result<Vec<(String, PathBuf)>, EvalError> {
    let rd = std::fs::read_dir(dir).map_err(|source| EvalError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut out: Vec<(String, PathBuf)> = rd
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .filter_map(|p| {
            let stem = p.file_stem()?.to_str()?.to_string();
            (!stem.starts_with("Multi_Models")).then_some((stem, p))
        })
        .collect();
    out.sort();
    Ok(out)
}

/// Learns a shape's model with the published protocol from demos 0-3 (every 2nd sample).
pub fn learn_shape(
    set: &DemoSet,
    max_components: usize,
    learner: Learner,
) -> Result<Model, EvalError> {
    let mut opts = LearnOptions {
        components: ComponentChoice::Auto {
            max: max_components,
        },
        ..LearnOptions::default()
    };
    opts.preprocessing.train_demos = Some((0, 3));
    opts.preprocessing.subsample = 2;
    Ok(match learner {
        Learner::Seds => learn(set, &opts, &mut |_| {})?,
        Learner::Lpv => learn_lpv(set, &opts, &LpvTuning::default(), &mut |_| {})?,
    })
}

/// Linear resampling of a demonstration at `rate_hz`, as a trajectory labelled `goal`.
pub fn resample(d: &Demonstration, rate_hz: f64, id: &str, goal: usize) -> Trajectory {
    let mut tr = Trajectory {
        id: id.to_string(),
        times: Vec::new(),
        positions: Vec::new(),
        goals: Vec::new(),
    };
    let (Some(&t0), Some(&t1)) = (d.times.first(), d.times.last()) else {
        return tr;
    };
    let dt = 1.0 / rate_hz;
    let mut j = 0;
    let mut t = t0;
    while t <= t1 + 1e-12 {
        while j + 1 < d.times.len() && d.times[j + 1] < t {
            j += 1;
        }
        let p = if j + 1 < d.times.len() {
            let (ta, tb) = (d.times[j], d.times[j + 1]);
            let f = if tb > ta {
                ((t - ta) / (tb - ta)).clamp(0.0, 1.0)
            } else {
                0.0
            };
            d.positions[j].lerp(d.positions[j + 1], f)
        } else {
            d.positions[j]
        };
        tr.times.push(t - t0);
        tr.positions.push(p);
        tr.goals.push(goal);
        t += dt;
    }
    tr
}

fn rotate(v: DVec3, deg: f64) -> DVec3 {
    let (s, c) = deg.to_radians().sin_cos();
    DVec3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// The two distractors for a path ending at its target: (beside the path, along the initial
/// heading — turned by up to 90° when the path itself runs through that point). Scale
/// S = max(|start − end|, half the path's extent); the beside goal lies 0.15 S from the path,
/// the heading goal at least that far; both keep 0.4 S from the target and 0.3 S apart.
pub fn distractors(path: &[DVec3]) -> Option<(DVec3, DVec3)> {
    let (s, e) = (*path.first()?, *path.last()?);
    let (lo, hi) = path.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(l, h), p| (l.min(*p), h.max(*p)),
    );
    let scale = s.distance(e).max(0.5 * (hi - lo).length());
    if scale.is_nan() || scale <= 0.0 {
        return None;
    }
    let k = path.iter().position(|p| p.distance(s) >= 0.1 * scale)?;
    let h = (path[k] - s).normalize_or_zero();
    let far_enough = |c: DVec3| c.distance(e) >= 0.4 * scale;
    // Not on the path either: a goal the hand actually passes through is a fair guess.
    let off_path = |c: DVec3| path.iter().all(|p| p.distance(c) >= 0.15 * scale);
    let heading = [0.0, 30.0, -30.0, 50.0, -50.0, 70.0, -70.0, 90.0, -90.0]
        .iter()
        .map(|&a| s + rotate(h, a) * scale)
        .find(|&c| far_enough(c) && off_path(c))?;
    // Arc-length positions along the path.
    let mut arc = vec![0.0];
    for w in path.windows(2) {
        arc.push(arc.last().copied().unwrap_or(0.0) + w[0].distance(w[1]));
    }
    let total = arc.last().copied().unwrap_or(0.0);
    let beside = [0.5, 0.4, 0.6, 0.3, 0.7].iter().find_map(|&f| {
        let i = arc
            .iter()
            .position(|&a| a >= f * total)?
            .min(path.len() - 2);
        let t = (path[i + 1] - path[i]).normalize_or_zero();
        let n = DVec3::new(-t.y, t.x, 0.0);
        [n, -n]
            .iter()
            .map(|n| path[i] + *n * (0.15 * scale))
            .filter(|&c| far_enough(c) && c.distance(heading) >= 0.3 * scale)
            .max_by(|a, b| a.distance(e).total_cmp(&b.distance(e)))
    })?;
    Some((beside, heading))
}

/// Runs the benchmark on the LASA files in `dir`.
pub fn run(dir: &Path, opts: &LasaOptions) -> Result<LasaReport, EvalError> {
    let mut report = LasaReport {
        shapes: Vec::new(),
        cases: Vec::new(),
    };
    let files = single_pattern_files(dir)?;
    let mut case_index = 0usize;
    for (shape, path) in files {
        if opts
            .only
            .as_ref()
            .is_some_and(|o| !o.split(',').any(|p| shape.contains(p)))
        {
            continue;
        }
        let set = load_demos(&path)?;
        let model = learn_shape(&set, opts.max_components, opts.learner)?;
        report
            .shapes
            .push((shape.clone(), model.params.components.len()));
        let gmr = Arc::new(model.gmr().clone());
        for d in set.demos.iter().filter(|d| (4..=6).contains(&d.index)) {
            let true_goal = case_index % 3;
            case_index += 1;
            let mut tr = resample(d, opts.rate_hz, &format!("{shape}-{}", d.index), true_goal);
            let Some((beside, heading)) = distractors(&tr.positions) else {
                continue;
            };
            let Some(&end) = tr.positions.last() else {
                continue;
            };
            let mut positions = [beside, heading];
            let mut goals = Vec::with_capacity(3);
            let mut next = positions.iter_mut();
            for g in 0..3 {
                let p = if g == true_goal {
                    end
                } else {
                    next.next().map_or(end, |p| *p)
                };
                goals.push(Goal {
                    id: ["A", "B", "C"][g].to_string(),
                    position: p,
                });
            }
            let goals = GoalSet {
                dim: set.dim,
                goals,
            };
            tr.goals.iter_mut().for_each(|g| *g = true_goal);
            let mut eval_opts = opts.eval.clone();
            eval_opts.keep_series |= opts.plot_dir.is_some();
            let e = evaluate(gmr.clone(), &goals, std::slice::from_ref(&tr), &eval_opts)?;
            let mut variants = Vec::with_capacity(opts.variants.len());
            for (method, config) in &opts.variants {
                let v = EvalOptions {
                    methods: vec![*method],
                    config: config.clone(),
                    keep_series: false,
                };
                let ev = evaluate(gmr.clone(), &goals, std::slice::from_ref(&tr), &v)?;
                variants.push(ev.method(*method).and_then(|r| r.accuracy).unwrap_or(0.0));
            }
            if let Some(dir) = &opts.plot_dir {
                super::plots::write_all(&dir.join(&tr.id), &goals, std::slice::from_ref(&tr), &e)?;
            }
            report.cases.push(LasaCase {
                shape: shape.clone(),
                demo: d.index,
                true_goal,
                samples: tr.len(),
                accuracy: e
                    .methods
                    .iter()
                    .map(|r| (r.method, r.accuracy.unwrap_or(0.0)))
                    .collect(),
                variants,
            });
        }
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distractors_keep_their_distance() {
        let path: Vec<DVec3> = (0..100)
            .map(|i| {
                let a = i as f64 / 99.0 * std::f64::consts::FRAC_PI_2;
                DVec3::new(-100.0 * a.cos(), -100.0 + 100.0 * a.sin(), 0.0)
                    - DVec3::new(0.0, 0.0, 0.0)
            })
            .collect();
        let e = *path.last().unwrap_or(&DVec3::ZERO);
        let (b, h) = distractors(&path).unwrap_or_else(|| panic!("no distractors"));
        let s = path[0].distance(e);
        assert!(b.distance(e) >= 0.4 * s && h.distance(e) >= 0.4 * s);
        assert!(b.distance(h) >= 0.3 * s);
        let nearest = path
            .iter()
            .map(|p| p.distance(b))
            .fold(f64::INFINITY, f64::min);
        assert!(nearest <= 0.16 * s + 1e-9, "{nearest}");
    }

    #[test]
    fn resampling_hits_the_rate() {
        let d = Demonstration {
            index: 0,
            times: (0..101).map(|i| i as f64 * 0.005).collect(),
            positions: (0..101).map(|i| DVec3::X * i as f64).collect(),
            velocities: vec![DVec3::ZERO; 101],
        };
        let tr = resample(&d, 50.0, "x", 1);
        assert_eq!(tr.len(), 26);
        assert!((tr.positions[1].x - 4.0).abs() < 1e-9);
        assert_eq!(tr.goals[3], 1);
    }
}
