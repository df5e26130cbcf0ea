//! Learning a stable behaviour model from demonstrations, as SEDS does it: preprocess,
//! normalise, choose K by BIC on an unconstrained GMM (EM only, cheap), initialise SEDS from
//! that GMM made stable, then optimise the SEDS objective once for the chosen K with L-BFGS.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use nalgebra::{DMatrix, SymmetricEigen};
use rand::SeedableRng;

use super::demos::DemoSet;
use super::gmm::{self, EmOptions, Gmm};
use super::lbfgs::{self, LbfgsOptions, StopReason};
use super::linalg;
use super::metrics;
use super::model_file::{Model, TrainingReport};
use super::params::{Component, SedsParams, MAX_COMPONENTS};
use super::preprocess::preprocess;
use super::preprocess::Preprocessing;
#[cfg(test)]
use super::seds::MAX_EM_INITS;
use super::seds::{Cost, NaturalComponent, SedsProblem, SedsTuning};
use super::{BehaviorError, LearnConfigError};

/// The largest K the BIC search tries unless told otherwise: the published LASA protocol's
/// 15 (Khansari-Zadeh & Billard), which every benchmark here uses. One place for it: `learn`
/// once defaulted to 10, and on LASA shapes the project had never seen LPV-DS then gave test
/// vRMSE 4.85 mm/s against 4.55 with 15.
pub const DEFAULT_MAX_COMPONENTS: usize = 15;

/// How many mixture components to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ComponentChoice {
    /// The K in 1..=max with the lowest BIC of the unconstrained GMM (as SEDS chooses K);
    /// `max` must lie in 1..=[`MAX_COMPONENTS`].
    Auto { max: usize },
    /// Exactly this K, in 1..=[`MAX_COMPONENTS`].
    Fixed(usize),
}

/// The SEDS objective.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// Mean squared velocity error (the SEDS default, and the one published LASA figures use).
    Mse,
    /// Negative log-likelihood of the joint mixture (paper eq. 5).
    Likelihood,
}

impl Objective {
    pub fn name(self) -> &'static str {
        match self {
            Objective::Mse => "mse",
            Objective::Likelihood => "likelihood",
        }
    }
}

/// Everything `learn` needs besides the data.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnOptions {
    pub preprocessing: Preprocessing,
    pub components: ComponentChoice,
    pub objective: Objective,
    /// Seeds k-means++; the same seed and data give the same model.
    pub seed: u64,
    /// L-BFGS iteration limit for the SEDS optimisation.
    pub max_iterations: usize,
}

impl Default for LearnOptions {
    fn default() -> Self {
        Self {
            preprocessing: Preprocessing::default(),
            components: ComponentChoice::Auto { max: 10 },
            objective: Objective::Mse,
            seed: 0,
            max_iterations: 1000,
        }
    }
}

impl LearnOptions {
    /// Refuses settings that cannot give a model, naming the field, before any data is
    /// touched: [`learn`] and [`learn_tuned`] call it first, and a front end can call it
    /// before it even loads the demonstrations. Nothing is clamped: a value out of range is
    /// an error, never silently a different model.
    pub fn check(&self) -> Result<(), LearnConfigError> {
        super::preprocess::validate(&self.preprocessing)?;
        match self.components {
            ComponentChoice::Fixed(0) => {
                return Err(LearnConfigError::new(
                    "components",
                    "a fixed number of components must be at least 1",
                ))
            }
            ComponentChoice::Fixed(k) if k > MAX_COMPONENTS => {
                return Err(LearnConfigError::new(
                    "components",
                    format!("must be at most {MAX_COMPONENTS} (the most a model holds), got {k}"),
                ))
            }
            ComponentChoice::Auto { max } if !(1..=MAX_COMPONENTS).contains(&max) => {
                return Err(LearnConfigError::new(
                    "components.max",
                    format!(
                        "the largest K that BIC tries must be in 1..={MAX_COMPONENTS}, got {max}"
                    ),
                ))
            }
            ComponentChoice::Fixed(_) | ComponentChoice::Auto { .. } => {}
        }
        if self.max_iterations == 0 {
            return Err(LearnConfigError::new(
                "max_iterations",
                "must be at least 1 (the SEDS optimisation would not run)",
            ));
        }
        Ok(())
    }
}

/// Where learning is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnStage {
    /// EM for K = `k` while choosing K (of `max`).
    Bic { k: usize, max: usize },
    /// SEDS optimisation with `k` components.
    Optimise { k: usize },
    /// Finished; `cost` is the final cost.
    Done { k: usize },
}

/// A progress report, for a progress bar.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearnProgress {
    pub stage: LearnStage,
    /// L-BFGS iteration (0 outside the optimisation).
    pub iteration: usize,
    pub max_iterations: usize,
    /// Current objective value (normalised units), NaN when not optimising.
    pub cost: f64,
}

/// Learns a globally asymptotically stable model from `demos`.
pub fn learn(
    demos: &DemoSet,
    opts: &LearnOptions,
    progress: &mut dyn FnMut(&LearnProgress),
) -> Result<Model, BehaviorError> {
    learn_tuned(demos, opts, &SedsTuning::default(), progress)
}

/// [`learn`] with explicit regularisation.
pub fn learn_tuned(
    demos: &DemoSet,
    opts: &LearnOptions,
    tuning: &SedsTuning,
    progress: &mut dyn FnMut(&LearnProgress),
) -> Result<Model, BehaviorError> {
    // Check every setting before any work (params → check → fit).
    opts.check()?;
    tuning.check()?;
    let started = Instant::now();
    let ScaledSamples {
        prepared,
        d,
        n,
        x,
        v,
        sx,
        sv,
    } = scaled_samples(demos, opts)?;
    let joint: Vec<f64> = (0..n)
        .flat_map(|i| {
            x[i * d..(i + 1) * d]
                .iter()
                .chain(&v[i * d..(i + 1) * d])
                .copied()
        })
        .collect();
    let em = EmOptions::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let lengths: Vec<usize> = prepared.demos.iter().map(|m| m.positions.len()).collect();
    // The GMM for one K: time-based (deterministic) or the best of `em_inits` k-means++ runs.
    let fit_k = |k: usize, rng: &mut rand_chacha::ChaCha8Rng| {
        if tuning.time_based_init {
            let assign = gmm::time_partition(&lengths, k);
            // A demonstration shorter than K samples leaves a phase empty: fall back.
            gmm::fit_from_partition(&joint, 2 * d, k, &assign, &em)
                .or_else(|_| gmm::fit_best(&joint, 2 * d, k, &em, tuning.em_inits, rng))
        } else {
            gmm::fit_best(&joint, 2 * d, k, &em, tuning.em_inits, rng)
        }
    };
    let (gmm, bic_table) = match opts.components {
        ComponentChoice::Fixed(k) => {
            progress(&LearnProgress {
                stage: LearnStage::Bic { k, max: k },
                iteration: 0,
                max_iterations: opts.max_iterations,
                cost: f64::NAN,
            });
            (fit_k(k, &mut rng)?.gmm, Vec::new())
        }
        // `max` is in 1..=MAX_COMPONENTS (checked above).
        ComponentChoice::Auto { max } => {
            gmm::check_supported(1, 2 * d, n)?;
            let mut best: Option<(f64, Gmm)> = None;
            let mut table = Vec::new();
            for k in 1..=max {
                if gmm::check_supported(k, 2 * d, n).is_err() {
                    break;
                }
                progress(&LearnProgress {
                    stage: LearnStage::Bic { k, max },
                    iteration: 0,
                    max_iterations: opts.max_iterations,
                    cost: f64::NAN,
                });
                let fit = fit_k(k, &mut rng)?;
                let b = gmm::bic(fit.log_likelihood, k, 2 * d, n);
                table.push((k, b));
                if best.as_ref().is_none_or(|(bb, _)| b < *bb) {
                    best = Some((b, fit.gmm));
                }
            }
            let Some((_, g)) = best else {
                return Err(too_many(1, n, 2 * d));
            };
            (g, table)
        }
    };
    let k = gmm.priors.len();
    let weights = match opts.objective {
        Objective::Mse => speed_weights(&v, d, tuning.speed_weight_gamma),
        Objective::Likelihood => Vec::new(),
    };
    let problem = SedsProblem {
        weights,
        dim: d,
        k,
        cost: match opts.objective {
            Objective::Mse => Cost::Mse,
            Objective::Likelihood => Cost::Likelihood,
        },
        x,
        v,
        delta: tuning.delta,
        sigma_floor: tuning.sigma_floor,
        density_weight: tuning.density_weight,
        direction_weight: match opts.objective {
            Objective::Mse => tuning.direction_weight,
            Objective::Likelihood => 0.0,
        },
        local_fit_weight: match opts.objective {
            Objective::Mse => tuning.local_fit_weight,
            Objective::Likelihood => 0.0,
        },
    };
    let lopts = LbfgsOptions {
        max_iterations: opts.max_iterations,
        ..LbfgsOptions::default()
    };
    let mut cost_fn = |th: &[f64], g: &mut [f64]| problem.cost_grad(th, g);
    // The first start is the BIC winner; further starts refit EM for the same K from other
    // k-means++ seeds. The lowest training cost wins.
    let mut best: Option<lbfgs::LbfgsResult> = None;
    for start in 0..tuning.restarts {
        let g = if start == 0 {
            gmm.clone()
        } else {
            gmm::fit(&joint, 2 * d, k, &em, &mut rng)?.gmm
        };
        let init = initial_components(&g, d, tuning.delta);
        let Some(theta0) = problem.pack(&init) else {
            continue;
        };
        let result = lbfgs::minimize(&mut cost_fn, theta0, &lopts, &mut |it, cost| {
            progress(&LearnProgress {
                stage: LearnStage::Optimise { k },
                iteration: it,
                max_iterations: opts.max_iterations,
                cost,
            })
        });
        if result.cost.is_finite() && best.as_ref().is_none_or(|b| result.cost < b.cost) {
            best = Some(result);
        }
    }
    let Some(result) = best else {
        return Err(BehaviorError::Learning {
            reason: "the SEDS objective is not finite at any initial guess from the GMM".into(),
        });
    };
    let comps = problem.unpack(&result.x);
    let params = SedsParams {
        dim: d,
        components: comps
            .iter()
            .map(|c| Component {
                prior: c.prior.max(1e-300),
                mu_x: c.mu.iter().map(|m| m * sx).collect(),
                sigma_x: symmetrised(&c.sigma, d, sx * sx),
                a: c.a.iter().map(|a| a * sv / sx).collect(),
            })
            .collect(),
    };
    let params = renormalised(params);
    let max_sym_eig = params.max_sym_eig();
    let mut report = TrainingReport {
        objective: opts.objective.name().into(),
        components: k,
        bic: bic_table,
        iterations: result.iterations,
        final_cost: result.cost,
        train_vrmse: f64::NAN,
        train_edot: None,
        max_sym_eig,
        samples: n,
        demos: prepared.demos.len(),
        seconds: 0.0,
        seed: opts.seed,
        stop: stop_name(result.stop).into(),
        warnings: prepared.warnings.clone(),
        tuning: Some(*tuning),
        lpv: None,
    };
    // Model::new refuses anything not provably stable.
    let model = Model::new(params.clone(), opts.preprocessing.clone(), report.clone())?;
    report.train_vrmse = metrics::vrmse(model.gmr(), &prepared);
    report.train_edot = Some(metrics::edot(model.gmr(), &prepared)).filter(|e| e.is_finite());
    report.seconds = started.elapsed().as_secs_f64();
    progress(&LearnProgress {
        stage: LearnStage::Done { k },
        iteration: result.iterations,
        max_iterations: opts.max_iterations,
        cost: result.cost,
    });
    Model::new(params, opts.preprocessing.clone(), report)
}

/// Weights (s̄ / max(|ξ̇_i|, 0.1 s̄))^γ normalised to mean 1, s̄ the mean speed. The plain MSE
/// is dominated by the fast middle of each motion; γ > 0 makes it care about the slow starts
/// and ends too, which is where held-out demonstrations begin (its effect on LASA is in
/// BENCHMARKS.md).
pub(super) fn speed_weights(v: &[f64], d: usize, gamma: f64) -> Vec<f64> {
    if gamma == 0.0 {
        return Vec::new();
    }
    let speeds: Vec<f64> = v
        .chunks(d)
        .map(|c| c.iter().map(|a| a * a).sum::<f64>().sqrt())
        .collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len().max(1) as f64;
    let w: Vec<f64> = speeds
        .iter()
        .map(|s| (mean / s.max(0.1 * mean)).powf(gamma))
        .collect();
    let wm = w.iter().sum::<f64>() / w.len().max(1) as f64;
    w.iter().map(|x| x / wm).collect()
}

pub(super) fn too_many(k: usize, samples: usize, dim: usize) -> BehaviorError {
    let parameters = gmm::parameter_count(k, dim);
    BehaviorError::TooManyComponents {
        components: k,
        samples,
        parameters,
        needed: parameters.div_ceil(dim).max(k * (dim + 1)),
    }
}

pub(super) fn stop_name(s: StopReason) -> &'static str {
    match s {
        StopReason::Gradient => "gradient below tolerance",
        StopReason::Progress => "no further progress",
        StopReason::Iterations => "iteration limit",
        StopReason::LineSearch => "line search found no better point",
    }
}

/// Positions and velocities of all samples, stride d.
/// The demonstrations preprocessed and flattened, positions and velocities each divided by
/// their RMS so that either learner fits numbers of order one; the learners multiply the
/// scales back into the parameters they learn.
pub(super) struct ScaledSamples {
    pub prepared: DemoSet,
    pub d: usize,
    /// Samples (points) over all demonstrations.
    pub n: usize,
    pub x: Vec<f64>,
    pub v: Vec<f64>,
    pub sx: f64,
    pub sv: f64,
}

/// Preprocesses and scales `demos` for a learner; refuses demonstrations that do not move.
pub(super) fn scaled_samples(
    demos: &DemoSet,
    opts: &LearnOptions,
) -> Result<ScaledSamples, BehaviorError> {
    let prepared = preprocess(demos, &opts.preprocessing)?;
    let d = prepared.dim;
    let (xs, vs) = flatten(&prepared);
    let n = xs.len() / d;
    let rms = |v: &[f64]| (v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64).sqrt();
    let (sx, sv) = (rms(&xs), rms(&vs));
    if !(sx > 0.0 && sv > 0.0) {
        return Err(BehaviorError::Learning {
            reason: "the demonstrations do not move (all positions or all velocities are zero)"
                .into(),
        });
    }
    let x = xs.iter().map(|a| a / sx).collect();
    let v = vs.iter().map(|a| a / sv).collect();
    Ok(ScaledSamples {
        prepared,
        d,
        n,
        x,
        v,
        sx,
        sv,
    })
}

pub(super) fn flatten(set: &DemoSet) -> (Vec<f64>, Vec<f64>) {
    let d = set.dim;
    let mut xs = Vec::with_capacity(set.samples() * d);
    let mut vs = Vec::with_capacity(set.samples() * d);
    for demo in &set.demos {
        for (p, v) in demo.positions.iter().zip(&demo.velocities) {
            for a in 0..d {
                xs.push(p[a]);
                vs.push(v[a]);
            }
        }
    }
    (xs, vs)
}

/// SEDS's starting point from the GMM on [ξ, ξ̇]: priors, position means and covariances as
/// they are; A^k = Σ_ξ̇ξ Σ_ξ⁻¹ with its symmetric part's eigenvalues clamped below −4δ (so
/// that it is stable with margin); Λ^k the GMM's conditional velocity covariance.
fn initial_components(g: &Gmm, d: usize, delta: f64) -> Vec<NaturalComponent> {
    let dd = 2 * d;
    g.priors
        .iter()
        .zip(&g.means)
        .zip(&g.covs)
        .map(|((&prior, mean), cov)| {
            let block = |r0: usize, c0: usize| -> Vec<f64> {
                let mut b = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..d {
                        b[i * d + j] = cov[(r0 + i) * dd + c0 + j];
                    }
                }
                b
            };
            let sxx = block(0, 0);
            let svx = block(d, 0);
            let svv = block(d, d);
            let sxx_m = DMatrix::from_row_slice(d, d, &sxx);
            let inv = sxx_m
                .clone()
                .try_inverse()
                .unwrap_or_else(|| DMatrix::identity(d, d));
            let a_gmm = DMatrix::from_row_slice(d, d, &svx) * &inv;
            let a = stabilise(&a_gmm, 4.0 * delta);
            // Λ = Σ_vv − Σ_vx Σ_xx⁻¹ Σ_xv (a Schur complement, positive definite).
            let svx_m = DMatrix::from_row_slice(d, d, &svx);
            let lam = DMatrix::from_row_slice(d, d, &svv) - &svx_m * &inv * svx_m.transpose();
            let lam = 0.5 * (&lam + lam.transpose()) + DMatrix::identity(d, d) * 1e-6;
            NaturalComponent {
                prior,
                mu: mean[..d].to_vec(),
                sigma: sxx,
                a: row_major(&a),
                lambda: row_major(&lam),
            }
        })
        .collect()
}

/// Keeps the skew part of `a` and clamps the eigenvalues of its symmetric part to ≤ −margin.
fn stabilise(a: &DMatrix<f64>, margin: f64) -> DMatrix<f64> {
    let sym = 0.5 * (a + a.transpose());
    let skew = 0.5 * (a - a.transpose());
    let eig = SymmetricEigen::new(sym);
    let clamped = eig.eigenvalues.map(|l| l.min(-margin));
    let sym = &eig.eigenvectors * DMatrix::from_diagonal(&clamped) * eig.eigenvectors.transpose();
    sym + skew
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let d = m.nrows();
    (0..d * d).map(|i| m[(i / d, i % d)]).collect()
}

fn symmetrised(s: &[f64], d: usize, scale: f64) -> Vec<f64> {
    let t = linalg::transpose(s, d);
    s.iter()
        .zip(&t)
        .map(|(a, b)| 0.5 * (a + b) * scale)
        .collect()
}

/// Priors summing to one exactly (softmax output can be off by rounding).
pub(super) fn renormalised(mut p: SedsParams) -> SedsParams {
    let s: f64 = p.components.iter().map(|c| c.prior).sum();
    p.components.iter_mut().for_each(|c| c.prior /= s);
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::Demonstration;
    use glam::DVec3;

    /// A demonstration set that learning would accept, so that a refusal can only come from
    /// the settings.
    fn demos() -> DemoSet {
        let demo = |index: usize, y0: f64| {
            let times: Vec<f64> = (0..40).map(|i| i as f64 * 0.05).collect();
            let positions: Vec<DVec3> = times
                .iter()
                .map(|t| DVec3::new(-(-t).exp() * 10.0, y0 * (-2.0 * t).exp(), 0.0))
                .collect();
            let velocities = crate::behavior::demos::forward_differences(&times, &positions);
            Demonstration {
                index,
                times,
                positions,
                velocities,
            }
        };
        DemoSet {
            dim: 2,
            demos: vec![demo(0, 3.0), demo(1, -2.0)],
            warnings: Vec::new(),
        }
    }

    /// `learn_tuned` must refuse at once (no progress reported: no EM ran) and name `field`.
    fn refused(opts: &LearnOptions, tuning: &SedsTuning, field: &str) {
        let mut calls = 0;
        let err = learn_tuned(&demos(), opts, tuning, &mut |_| calls += 1)
            .expect_err("invalid settings were accepted");
        match &err {
            BehaviorError::Config(e) => assert_eq!(e.field, field, "{err}"),
            other => panic!("expected a config error naming {field}, got {other}"),
        }
        assert!(err.to_string().contains(field), "{err}");
        assert_eq!(calls, 0, "the fit started before the settings were refused");
    }

    /// An edit that makes a setting invalid, and the field the refusal must name.
    type Case<T> = (fn(&mut T), &'static str);

    fn with(components: ComponentChoice) -> LearnOptions {
        LearnOptions {
            components,
            ..LearnOptions::default()
        }
    }

    #[test]
    fn zero_components_are_refused_before_the_fit() {
        refused(
            &with(ComponentChoice::Fixed(0)),
            &SedsTuning::default(),
            "components",
        );
    }

    #[test]
    fn more_components_than_a_model_holds_are_refused() {
        let k = MAX_COMPONENTS + 1;
        refused(
            &with(ComponentChoice::Fixed(k)),
            &SedsTuning::default(),
            "components",
        );
    }

    #[test]
    fn auto_max_out_of_range_is_refused_not_clamped() {
        for max in [0, MAX_COMPONENTS + 1, 1000] {
            let opts = with(ComponentChoice::Auto { max });
            refused(&opts, &SedsTuning::default(), "components.max");
        }
        for max in [1, MAX_COMPONENTS] {
            assert_eq!(with(ComponentChoice::Auto { max }).check(), Ok(()));
        }
    }

    #[test]
    fn zero_iterations_are_refused() {
        let opts = LearnOptions {
            max_iterations: 0,
            ..LearnOptions::default()
        };
        refused(&opts, &SedsTuning::default(), "max_iterations");
    }

    #[test]
    fn preprocessing_settings_are_refused_naming_their_field() {
        let cases: [Case<Preprocessing>; 5] = [
            (|p| p.smoothing_window = 0, "preprocessing.smoothing_window"),
            (|p| p.subsample = 0, "preprocessing.subsample"),
            (
                |p| p.trim_speed_fraction = 1.0,
                "preprocessing.trim_speed_fraction",
            ),
            (
                |p| p.trim_speed_fraction = f64::NAN,
                "preprocessing.trim_speed_fraction",
            ),
            (
                |p| p.train_demos = Some((3, 1)),
                "preprocessing.train_demos",
            ),
        ];
        for (edit, field) in cases {
            let mut opts = LearnOptions::default();
            edit(&mut opts.preprocessing);
            refused(&opts, &SedsTuning::default(), field);
        }
    }

    #[test]
    fn tuning_settings_are_refused_naming_their_field() {
        let cases: [Case<SedsTuning>; 10] = [
            (|t| t.delta = 0.0, "tuning.delta"),
            (|t| t.delta = f64::INFINITY, "tuning.delta"),
            (|t| t.sigma_floor = -1.0, "tuning.sigma_floor"),
            (|t| t.density_weight = f64::NAN, "tuning.density_weight"),
            (|t| t.speed_weight_gamma = -0.5, "tuning.speed_weight_gamma"),
            (|t| t.direction_weight = -1.0, "tuning.direction_weight"),
            (|t| t.local_fit_weight = f64::NAN, "tuning.local_fit_weight"),
            (|t| t.restarts = 0, "tuning.restarts"),
            (|t| t.em_inits = 0, "tuning.em_inits"),
            (|t| t.em_inits = MAX_EM_INITS + 1, "tuning.em_inits"),
        ];
        for (edit, field) in cases {
            let mut tuning = SedsTuning::default();
            edit(&mut tuning);
            refused(&LearnOptions::default(), &tuning, field);
        }
    }

    #[test]
    fn the_defaults_pass_the_check() {
        assert_eq!(LearnOptions::default().check(), Ok(()));
        assert_eq!(SedsTuning::default().check(), Ok(()));
    }
}
