//! The LPV-DS learner: f̂(ξ) = Σ_k γ_k(ξ) A^k ξ with the scheduling weights γ_k from a GMM
//! fitted on positions, and every A^k stable with respect to one learned Lyapunov function
//! V(ξ) = ξᵀPξ, A^kᵀP + PA^k ≺ 0 (Figueroa & Billard, CoRL 2018, "A Physically-Consistent
//! Bayesian Non-Parametric Mixture Model for Dynamical System Learning", objective O2).
//!
//! Why it is written in the SEDS parameter form: with μ_ξ̇ = A^k μ_ξ and Σ_ξ̇ξ = A^k Σ_ξ the
//! joint GMM's regression is exactly Σ_k γ_k(ξ) A^k ξ, so [`super::Gmr`], rollouts and every
//! predictor take an LPV-DS model unchanged; only the stability certificate differs (a
//! learned P instead of P = I), and the model file carries it.
//!
//! Why not a semidefinite solver: the paper solves the A^k from an SDP, and `clarabel` could
//! do it, but its PSD cones need its `sdp` feature, which links a system BLAS/LAPACK into
//! the core crate and so into the main binary. The constraint here is tiny (d ≤ 3), and it
//! has an exact parameterisation that is stable by construction: for P ≻ 0,
//! A^kᵀP + PA^k ≼ −2εP holds iff PA^k = S^k − Q^k − εP with S^k skew-symmetric and
//! Q^k ≽ 0. So A^k = P⁻¹(S^k − L^k L^kᵀ) − εI with P = L_P L_Pᵀ, and the velocity error is
//! minimised over (L_P, S^k, L^k) with the crate's L-BFGS, P and the A^k jointly as in O2.
//! Every iterate, not only the optimum, is a stable model, so an early stop is still safe.
//!
//! With the GMM fixed, the velocity error is a quadratic form in the A^k whose coefficients
//! (Σ_i γ_ik γ_il ξ_i ξ_iᵀ, Σ_i γ_ik ξ̇_i ξ_iᵀ) are accumulated once, so one cost evaluation
//! costs O(K² d³), independent of the number of samples: learning takes milliseconds after EM.
//!
//! Two steps beyond the paper's EM-LPV-DS, both chosen by the leave-shapes-out benchmark:
//! the scheduling GMM is refined to be physically consistent ([`super::lpv_refine`], joint
//! EM with the A^k, re-fitting the A^k each round), and the scheduling weights use its
//! covariances widened by τ, so neighbouring A^k blend smoothly and the model generalises
//! to demonstrations it has not seen (docs/design-notes.md, LPV-DS).

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use std::time::Instant;

use nalgebra::{DMatrix, DVector, SymmetricEigen};
use rand::SeedableRng;

use super::gmm::{self, EmOptions, Gmm};
use super::lbfgs::{self, LbfgsOptions};
use super::learn::{
    renormalised, scaled_samples, speed_weights, stop_name, too_many, ComponentChoice,
    LearnOptions, LearnProgress, LearnStage, ScaledSamples,
};
use super::lpv_refine;
pub use super::lpv_tuning::{LpvTuning, MAX_REFINE_ROUNDS};
use super::metrics;
use super::model_file::{Learner, Model, TrainingReport};
use super::params::{Component, SedsParams};
use super::BehaviorError;

/// Learns an LPV-DS model from `demos` (`opts.objective` is not used: the fit is the
/// weighted mean squared velocity error).
pub fn learn_lpv(
    demos: &super::DemoSet,
    opts: &LearnOptions,
    tuning: &LpvTuning,
    progress: &mut dyn FnMut(&LearnProgress),
) -> Result<Model, BehaviorError> {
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
    let (g, bic) = choose_gmm(&x, &v, d, opts, tuning, progress)?;
    let k = g.priors.len();
    let weights = speed_weights(&v, d, tuning.speed_weight_gamma);
    let lopts = LbfgsOptions {
        max_iterations: opts.max_iterations,
        ..LbfgsOptions::default()
    };
    let mut current = fit_dynamics(
        position_marginal(&g, d),
        &x,
        &v,
        &weights,
        d,
        tuning,
        None,
        &lopts,
        progress,
    )?;
    let mut iterations = current.result.iterations;
    let mut best = current.clone();
    // Each round starts from the previous round's A^k and P, a few steps from its optimum:
    // a quarter of the budget keeps the rounds' cost below the first fit's.
    let round_lopts = LbfgsOptions {
        max_iterations: (opts.max_iterations / 4).max(1),
        ..lopts
    };
    // The refinement keeps the round whose mixture fits the training velocities best: the
    // joint likelihood EM raises is not the velocity error the model is judged by.
    for _ in 0..tuning.refine_rounds {
        let (_, a) = current.problem.unpack(&current.result.x);
        let h =
            lpv_refine::joint_responsibilities(&current.marginal, &a, &current.gamma, &x, &v, d)?;
        let moved = gmm::m_step(&x, &h, k, d, EmOptions::default().regularization);
        let next = fit_dynamics(
            moved,
            &x,
            &v,
            &weights,
            d,
            tuning,
            Some(current.result.x.clone()),
            &round_lopts,
            progress,
        )?;
        iterations += next.result.iterations;
        if next.error < best.error {
            best = next.clone();
        }
        current = next;
    }
    let Fit {
        marginal,
        problem,
        result,
        ..
    } = best;
    let (p, a_norm) = problem.unpack(&result.x);
    // P is defined up to a positive factor; scale it to a largest eigenvalue of one so the
    // file's figures are comparable across models.
    let p_max = SymmetricEigen::new(p.clone()).eigenvalues.max();
    let p = p / p_max;
    let params = renormalised(SedsParams {
        dim: d,
        components: (0..k)
            .map(|c| Component {
                prior: marginal.priors[c].max(1e-300),
                mu_x: marginal.means[c].iter().map(|m| m * sx).collect(),
                sigma_x: marginal.covs[c]
                    .iter()
                    .map(|s| s * sx * sx * tuning.schedule_scale)
                    .collect(),
                a: row_major(&a_norm[c]).iter().map(|a| a * sv / sx).collect(),
            })
            .collect(),
    });
    let lyapunov = row_major(&p);
    let mut report = TrainingReport {
        objective: "mse".into(),
        components: k,
        bic,
        iterations,
        final_cost: result.cost,
        train_vrmse: f64::NAN,
        train_edot: None,
        max_sym_eig: f64::NAN,
        samples: n,
        demos: prepared.demos.len(),
        seconds: 0.0,
        seed: opts.seed,
        stop: stop_name(result.stop).into(),
        warnings: prepared.warnings.clone(),
        tuning: None,
        lpv: Some(*tuning),
    };
    // The model refuses anything whose certificate does not hold.
    let model = Model::with_lyapunov(
        params.clone(),
        opts.preprocessing.clone(),
        report.clone(),
        Learner::Lpv,
        Some(lyapunov.clone()),
    )?;
    report.max_sym_eig = model.lyapunov_max_eig();
    report.train_vrmse = metrics::vrmse(model.gmr(), &prepared);
    report.train_edot = Some(metrics::edot(model.gmr(), &prepared)).filter(|e| e.is_finite());
    report.seconds = started.elapsed().as_secs_f64();
    progress(&LearnProgress {
        stage: LearnStage::Done { k },
        iteration: result.iterations,
        max_iterations: opts.max_iterations,
        cost: result.cost,
    });
    Model::with_lyapunov(
        params,
        opts.preprocessing.clone(),
        report,
        Learner::Lpv,
        Some(lyapunov),
    )
}

/// One fit of the A^k (and P) for a fixed scheduling GMM.
#[derive(Clone)]
struct Fit {
    marginal: Gmm,
    /// γ_ik of `marginal` on the training samples.
    gamma: Vec<f64>,
    problem: Problem,
    result: lbfgs::LbfgsResult,
    /// The weighted mean squared velocity error of the mixture alone (no local-fit or
    /// ridge term), normalised units: what the refinement rounds are compared by.
    error: f64,
}

/// Fits P and the A^k by L-BFGS for the scheduling weights of `marginal`, from `start` or
/// from the projected least-squares guess.
#[allow(clippy::too_many_arguments)]
fn fit_dynamics(
    marginal: Gmm,
    x: &[f64],
    v: &[f64],
    weights: &[f64],
    d: usize,
    tuning: &LpvTuning,
    start: Option<Vec<f64>>,
    lopts: &LbfgsOptions,
    progress: &mut dyn FnMut(&LearnProgress),
) -> Result<Fit, BehaviorError> {
    let k = marginal.priors.len();
    let gamma = responsibilities(&scaled_covariances(&marginal, tuning.schedule_scale), x, d)?;
    let moments = Moments::new(x, v, &gamma, weights, d, k);
    let problem = Problem {
        d,
        k,
        moments,
        margin: tuning.margin,
        ridge: tuning.ridge,
        local_fit: tuning.local_fit,
    };
    let theta0 = start.unwrap_or_else(|| problem.initial_guess());
    let mut cost_fn = |th: &[f64], grad: &mut [f64]| problem.cost_grad(th, grad);
    let result = lbfgs::minimize(&mut cost_fn, theta0, lopts, &mut |it, cost| {
        progress(&LearnProgress {
            stage: LearnStage::Optimise { k },
            iteration: it,
            max_iterations: lopts.max_iterations,
            cost,
        })
    });
    if !result.cost.is_finite() {
        return Err(BehaviorError::Learning {
            reason: format!("the LPV-DS velocity error became {}", result.cost),
        });
    }
    let (_, a) = problem.unpack(&result.x);
    let error = problem.mixture_error(&a);
    Ok(Fit {
        marginal,
        gamma,
        problem,
        result,
        error,
    })
}

/// EM on the clustering features for the chosen or BIC-best K, with the BIC table.
fn choose_gmm(
    x: &[f64],
    v: &[f64],
    d: usize,
    opts: &LearnOptions,
    tuning: &LpvTuning,
    progress: &mut dyn FnMut(&LearnProgress),
) -> Result<(Gmm, Vec<(usize, f64)>), BehaviorError> {
    let n = x.len() / d;
    let beta = tuning.direction_feature;
    let fd = if beta > 0.0 { 2 * d } else { d };
    let features: Vec<f64> = if beta > 0.0 {
        (0..n)
            .flat_map(|i| {
                let vi = &v[i * d..(i + 1) * d];
                let s = vi.iter().map(|a| a * a).sum::<f64>().sqrt();
                let dir: Vec<f64> = vi
                    .iter()
                    .map(|a| if s > 0.0 { beta * a / s } else { 0.0 })
                    .collect();
                x[i * d..(i + 1) * d].iter().copied().chain(dir)
            })
            .collect()
    } else {
        x.to_vec()
    };
    let em = EmOptions::default();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
    let stage = |k, max| LearnProgress {
        stage: LearnStage::Bic { k, max },
        iteration: 0,
        max_iterations: opts.max_iterations,
        cost: f64::NAN,
    };
    match opts.components {
        ComponentChoice::Fixed(k) => {
            progress(&stage(k, k));
            let fit = gmm::fit_best(&features, fd, k, &em, tuning.em_inits, &mut rng)?;
            Ok((fit.gmm, Vec::new()))
        }
        ComponentChoice::Auto { max } => {
            gmm::check_supported(1, fd, n)?;
            let mut best: Option<(f64, Gmm)> = None;
            let mut table = Vec::new();
            for k in 1..=max {
                if gmm::check_supported(k, fd, n).is_err() {
                    break;
                }
                progress(&stage(k, max));
                let fit = gmm::fit_best(&features, fd, k, &em, tuning.em_inits, &mut rng)?;
                let b = gmm::bic(fit.log_likelihood, k, fd, n);
                table.push((k, b));
                if best.as_ref().is_none_or(|(bb, _)| b < *bb) {
                    best = Some((b, fit.gmm));
                }
            }
            best.map(|(_, g)| (g, table))
                .ok_or_else(|| too_many(1, n, fd))
        }
    }
}

/// The position part of a GMM fitted on [ξ, ·]: priors, μ_ξ and Σ_ξξ (symmetrised).
fn position_marginal(g: &Gmm, d: usize) -> Gmm {
    let fd = g.dim;
    Gmm {
        dim: d,
        priors: g.priors.clone(),
        means: g.means.iter().map(|m| m[..d].to_vec()).collect(),
        covs: g
            .covs
            .iter()
            .map(|c| {
                let mut s = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..d {
                        s[i * d + j] = 0.5 * (c[i * fd + j] + c[j * fd + i]);
                    }
                }
                s
            })
            .collect(),
    }
}

/// `g` with every covariance multiplied by `tau`.
fn scaled_covariances(g: &Gmm, tau: f64) -> Gmm {
    let mut out = g.clone();
    out.covs
        .iter_mut()
        .for_each(|c| c.iter_mut().for_each(|s| *s *= tau));
    out
}

/// γ_ik = π_k N(ξ_i; μ_k, Σ_k) / Σ_j π_j N(ξ_i; μ_j, Σ_j), row-major n × K, computed as GMR
/// computes it (log-sum-exp), so the fit sees the weights the model will use.
fn responsibilities(g: &Gmm, x: &[f64], d: usize) -> Result<Vec<f64>, BehaviorError> {
    let mut out = lpv_refine::position_log_terms(g, x, d)?;
    lpv_refine::normalise_rows(&mut out, g.priors.len());
    Ok(out)
}

/// The sufficient statistics of the weighted velocity error, divided by the total weight:
/// C_kl = Σ w γ_k γ_l ξξᵀ, B_k = Σ w γ_k ξ̇ξᵀ, D_k = Σ w γ_k ξξᵀ (local fit), vv = Σ w |ξ̇|².
#[derive(Clone)]
struct Moments {
    c: Vec<DMatrix<f64>>,
    b: Vec<DMatrix<f64>>,
    dk: Vec<DMatrix<f64>>,
    vv: f64,
}

impl Moments {
    fn new(x: &[f64], v: &[f64], gamma: &[f64], w: &[f64], d: usize, k: usize) -> Self {
        let n = x.len() / d;
        let mut c = vec![DMatrix::zeros(d, d); k * k];
        let mut b = vec![DMatrix::zeros(d, d); k];
        let mut dk = vec![DMatrix::zeros(d, d); k];
        let mut vv = 0.0;
        let mut total = 0.0;
        for i in 0..n {
            let wi = if w.is_empty() { 1.0 } else { w[i] };
            total += wi;
            let xi = DVector::from_column_slice(&x[i * d..(i + 1) * d]);
            let vi = DVector::from_column_slice(&v[i * d..(i + 1) * d]);
            let xx = &xi * xi.transpose();
            let vx = &vi * xi.transpose();
            vv += wi * vi.norm_squared();
            let g = &gamma[i * k..(i + 1) * k];
            for a in 0..k {
                if g[a] < 1e-12 {
                    continue;
                }
                b[a] += &vx * (wi * g[a]);
                dk[a] += &xx * (wi * g[a]);
                for l in 0..k {
                    if g[l] >= 1e-12 {
                        c[a * k + l] += &xx * (wi * g[a] * g[l]);
                    }
                }
            }
        }
        let s = 1.0 / total.max(f64::MIN_POSITIVE);
        c.iter_mut().for_each(|m| *m *= s);
        b.iter_mut().for_each(|m| *m *= s);
        dk.iter_mut().for_each(|m| *m *= s);
        Self {
            c,
            b,
            dk,
            vv: vv * s,
        }
    }
}

/// The optimisation over θ = [L_P (lower triangle), then per component S^k (strict upper
/// triangle) and L^k (lower triangle)].
#[derive(Clone)]
struct Problem {
    d: usize,
    k: usize,
    moments: Moments,
    margin: f64,
    ridge: f64,
    local_fit: f64,
}

/// Weight of (ln det P)²: P is defined up to a positive factor, this pins the factor
/// without otherwise constraining P.
const SCALE_PIN: f64 = 1e-3;

impl Problem {
    fn tri(&self) -> usize {
        self.d * (self.d + 1) / 2
    }
    fn skew(&self) -> usize {
        self.d * (self.d - 1) / 2
    }
    fn per_component(&self) -> usize {
        self.tri() + self.skew()
    }

    fn lower(&self, th: &[f64]) -> DMatrix<f64> {
        let d = self.d;
        let mut l = DMatrix::zeros(d, d);
        let mut t = 0;
        for i in 0..d {
            for j in 0..=i {
                l[(i, j)] = th[t];
                t += 1;
            }
        }
        l
    }

    fn skew_matrix(&self, th: &[f64]) -> DMatrix<f64> {
        let d = self.d;
        let mut s = DMatrix::zeros(d, d);
        let mut t = 0;
        for i in 0..d {
            for j in i + 1..d {
                s[(i, j)] = th[t];
                s[(j, i)] = -th[t];
                t += 1;
            }
        }
        s
    }

    /// P, P⁻¹, and per component M^k = S^k − L^k L^kᵀ and A^k = P⁻¹M^k − εI.
    #[allow(clippy::type_complexity)]
    fn expand(
        &self,
        th: &[f64],
    ) -> (
        DMatrix<f64>,
        DMatrix<f64>,
        DMatrix<f64>,
        Vec<DMatrix<f64>>,
        Vec<DMatrix<f64>>,
        Vec<DMatrix<f64>>,
    ) {
        let (d, tri, skew) = (self.d, self.tri(), self.skew());
        let lp = self.lower(&th[..tri]);
        let p = &lp * lp.transpose();
        let p_inv = p
            .clone()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::from_element(d, d, f64::NAN));
        let mut ms = Vec::with_capacity(self.k);
        let mut ls = Vec::with_capacity(self.k);
        let mut a = Vec::with_capacity(self.k);
        for c in 0..self.k {
            let o = tri + c * self.per_component();
            let s = self.skew_matrix(&th[o..o + skew]);
            let l = self.lower(&th[o + skew..o + skew + tri]);
            let m = s - &l * l.transpose();
            a.push(&p_inv * &m - DMatrix::identity(d, d) * self.margin);
            ms.push(m);
            ls.push(l);
        }
        (lp, p, p_inv, ms, ls, a)
    }

    /// P and the A^k (normalised units) of θ.
    fn unpack(&self, th: &[f64]) -> (DMatrix<f64>, Vec<DMatrix<f64>>) {
        let (_, p, _, _, _, a) = self.expand(th);
        (p, a)
    }

    /// The weighted mean squared velocity error of the mixture Σ_k γ_k A^k ξ alone.
    fn mixture_error(&self, a: &[DMatrix<f64>]) -> f64 {
        let (k, m) = (self.k, &self.moments);
        let mut cost = m.vv;
        for r in 0..k {
            let mut mix = DMatrix::zeros(self.d, self.d);
            for l in 0..k {
                mix += &a[l] * &m.c[r * k + l];
            }
            cost += a[r].dot(&mix) - 2.0 * a[r].dot(&m.b[r]);
        }
        cost
    }

    /// The cost of the A^k and its gradient with respect to them.
    fn cost_in_a(&self, a: &[DMatrix<f64>]) -> (f64, Vec<DMatrix<f64>>) {
        let k = self.k;
        let m = &self.moments;
        let mut cost = m.vv * (1.0 + self.local_fit);
        let mut grads = Vec::with_capacity(k);
        for r in 0..k {
            let mut mix = DMatrix::zeros(self.d, self.d);
            for l in 0..k {
                mix += &a[l] * &m.c[r * k + l];
            }
            let local = &a[r] * &m.dk[r];
            cost += a[r].dot(&mix) - 2.0 * a[r].dot(&m.b[r]);
            cost += self.local_fit * (a[r].dot(&local) - 2.0 * a[r].dot(&m.b[r]));
            cost += self.ridge * a[r].norm_squared();
            grads.push(
                (mix - &m.b[r]) * 2.0
                    + (local - &m.b[r]) * (2.0 * self.local_fit)
                    + &a[r] * (2.0 * self.ridge),
            );
        }
        (cost, grads)
    }

    fn cost_grad(&self, th: &[f64], grad: &mut [f64]) -> f64 {
        let (d, tri, skew) = (self.d, self.tri(), self.skew());
        let (lp, _p, p_inv, ms, ls, a) = self.expand(th);
        let (mut cost, ga) = self.cost_in_a(&a);
        grad.iter_mut().for_each(|g| *g = 0.0);
        // dA = P⁻¹ dM − P⁻¹ dP P⁻¹ M.
        let mut gp = DMatrix::zeros(d, d);
        for c in 0..self.k {
            let h = &p_inv * &ga[c];
            gp -= &h * ms[c].transpose() * &p_inv;
            let o = tri + c * self.per_component();
            let mut t = 0;
            for i in 0..d {
                for j in i + 1..d {
                    grad[o + t] = h[(i, j)] - h[(j, i)];
                    t += 1;
                }
            }
            let gl = -(&h + h.transpose()) * &ls[c];
            let mut t = 0;
            for i in 0..d {
                for j in 0..=i {
                    grad[o + skew + t] = gl[(i, j)];
                    t += 1;
                }
            }
        }
        // P = L_P L_Pᵀ: ∂/∂L_P = (G + Gᵀ) L_P; plus the scale pin on ln det P.
        let log_det: f64 = (0..d).map(|i| 2.0 * lp[(i, i)].abs().ln()).sum();
        cost += SCALE_PIN * log_det * log_det;
        let glp = (&gp + gp.transpose()) * &lp;
        let mut t = 0;
        for i in 0..d {
            for j in 0..=i {
                grad[t] = glp[(i, j)];
                if i == j {
                    grad[t] += SCALE_PIN * 2.0 * log_det * 2.0 / lp[(i, i)];
                }
                t += 1;
            }
        }
        if cost.is_finite() {
            cost
        } else {
            f64::INFINITY
        }
    }

    /// P = I and each A^k the unconstrained least-squares fit projected onto
    /// A + Aᵀ ≼ −4εI (skew part kept, symmetric part's eigenvalues clamped), so that L-BFGS
    /// starts from the best model stable in the Euclidean metric.
    fn initial_guess(&self) -> Vec<f64> {
        let (d, k, tri, skew) = (self.d, self.k, self.tri(), self.skew());
        let mut th = vec![0.0; tri + k * self.per_component()];
        let mut t = 0;
        for i in 0..d {
            for j in 0..=i {
                th[t] = if i == j { 1.0 } else { 0.0 };
                t += 1;
            }
        }
        let a_ls = self.least_squares();
        for c in 0..k {
            // PA = M − εP with P = I: M = A + εI.
            let m = &a_ls[c] + DMatrix::identity(d, d) * self.margin;
            let s = (&m - m.transpose()) * 0.5;
            let sym = (&m + m.transpose()) * 0.5;
            let eig = SymmetricEigen::new(-sym);
            let q_vals = eig.eigenvalues.map(|l| l.max(self.margin));
            let q =
                &eig.eigenvectors * DMatrix::from_diagonal(&q_vals) * eig.eigenvectors.transpose();
            let l = q
                .cholesky()
                .map(|c| c.l())
                .unwrap_or_else(|| DMatrix::identity(d, d));
            let o = tri + c * self.per_component();
            let mut t = 0;
            for i in 0..d {
                for j in i + 1..d {
                    th[o + t] = s[(i, j)];
                    t += 1;
                }
            }
            let mut t = 0;
            for i in 0..d {
                for j in 0..=i {
                    th[o + skew + t] = l[(i, j)];
                    t += 1;
                }
            }
        }
        th
    }

    /// The A^k minimising the quadratic cost without the stability constraint (normal
    /// equations of the K·d² unknowns; the ridge keeps them regular).
    fn least_squares(&self) -> Vec<DMatrix<f64>> {
        let (d, k) = (self.d, self.k);
        let nn = k * d * d;
        // Unknown index: component c, row r, column s → c·d² + r·d + s. The cost's Hessian
        // is block-diagonal in r: H[(c,r,s),(l,r,u)] = 2(C_cl + μ δ_cl D_c + λ δ_cl δ_su)[s,u].
        let mut h = DMatrix::zeros(nn, nn);
        let mut rhs = DVector::zeros(nn);
        let m = &self.moments;
        for c in 0..k {
            for r in 0..d {
                for s in 0..d {
                    let row = c * d * d + r * d + s;
                    rhs[row] = (1.0 + self.local_fit) * m.b[c][(r, s)];
                    for l in 0..k {
                        for u in 0..d {
                            let col = l * d * d + r * d + u;
                            let mut v = m.c[c * k + l][(s, u)];
                            if l == c {
                                v += self.local_fit * m.dk[c][(s, u)];
                                if s == u {
                                    v += self.ridge.max(1e-9);
                                }
                            }
                            h[(row, col)] = v;
                        }
                    }
                }
            }
        }
        let sol = h
            .cholesky()
            .map(|ch| ch.solve(&rhs))
            .unwrap_or_else(|| DVector::zeros(nn));
        (0..k)
            .map(|c| DMatrix::from_row_slice(d, d, &sol.as_slice()[c * d * d..(c + 1) * d * d]))
            .collect()
    }
}

fn row_major(m: &DMatrix<f64>) -> Vec<f64> {
    let d = m.nrows();
    (0..d * d).map(|i| m[(i / d, i % d)]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::learn::flatten;
    use crate::behavior::preprocess::preprocess;
    use crate::behavior::{DemoSet, Demonstration};
    use glam::DVec3;

    /// Demonstrations of a spiral into the origin: far from the origin the motion turns
    /// away from the straight line, which a P = I model (A + Aᵀ ≺ 0) cannot follow as
    /// closely as one with a learned P.
    fn spiral(demos: usize) -> DemoSet {
        let a = DMatrix::from_row_slice(2, 2, &[-0.3, -4.0, 0.5, -0.3]);
        let set = (0..demos)
            .map(|index| {
                let angle = index as f64 * 0.7;
                let mut p = DVector::from_column_slice(&[100.0 * angle.cos(), 100.0 * angle.sin()]);
                let dt = 0.01;
                let mut times = Vec::new();
                let mut positions = Vec::new();
                for i in 0..2000 {
                    times.push(i as f64 * dt);
                    positions.push(DVec3::new(p[0], p[1], 0.0));
                    p = &p + (&a * &p) * dt;
                }
                let velocities = crate::behavior::demos::forward_differences(&times, &positions);
                Demonstration {
                    index,
                    times,
                    positions,
                    velocities,
                }
            })
            .collect();
        DemoSet {
            dim: 2,
            demos: set,
            warnings: Vec::new(),
        }
    }

    fn opts(k: usize) -> LearnOptions {
        LearnOptions {
            components: ComponentChoice::Fixed(k),
            ..LearnOptions::default()
        }
    }

    #[test]
    fn the_learned_model_is_stable_in_its_own_metric_and_fits_a_linear_system() {
        let demos = spiral(3);
        let model = learn_lpv(&demos, &opts(1), &LpvTuning::default(), &mut |_| {}).unwrap();
        assert_eq!(model.learner, Learner::Lpv);
        assert!(model.lyapunov_max_eig() < 0.0);
        // One component can represent the generating system exactly (it is stable with a
        // suitable P), so the fit must be close: the RMS speed is ~100 mm/s.
        let t = &model.training;
        assert!(t.train_vrmse < 3.0, "train vRMSE {}", t.train_vrmse);
        let edot = t.train_edot.unwrap_or(f64::NAN);
        assert!((0.0..0.1).contains(&edot), "train ė {edot}");
        assert_eq!(model.gmr().train_edot(), Some(edot));
        // A + Aᵀ of that system has a positive eigenvalue: the fit needed P ≠ I.
        assert!(
            model.params.max_sym_eig() > 0.0,
            "P = I would have sufficed"
        );
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let demos = spiral(2);
        let prepared = preprocess(&demos, &LearnOptions::default().preprocessing).unwrap();
        let (x, v) = flatten(&prepared);
        let x: Vec<f64> = x.iter().map(|a| a / 50.0).collect();
        let v: Vec<f64> = v.iter().map(|a| a / 200.0).collect();
        let k = 3;
        let gamma: Vec<f64> = (0..x.len() / 2)
            .flat_map(|i| {
                let w = [1.0 + (i % 3) as f64, 1.0 + (i % 5) as f64, 2.0];
                let s: f64 = w.iter().sum();
                w.map(|a| a / s)
            })
            .collect();
        let problem = Problem {
            d: 2,
            k,
            moments: Moments::new(&x, &v, &gamma, &[], 2, k),
            margin: 0.05,
            ridge: 0.01,
            local_fit: 0.2,
        };
        let th: Vec<f64> = (0..3 + k * 4)
            .map(|i| 0.3 + 0.1 * ((i * 7) % 5) as f64 - if i == 1 { 0.5 } else { 0.0 })
            .collect();
        let mut g = vec![0.0; th.len()];
        problem.cost_grad(&th, &mut g);
        let mut scratch = vec![0.0; th.len()];
        for i in 0..th.len() {
            let h = 1e-6;
            let mut plus = th.clone();
            plus[i] += h;
            let mut minus = th.clone();
            minus[i] -= h;
            let fd = (problem.cost_grad(&plus, &mut scratch)
                - problem.cost_grad(&minus, &mut scratch))
                / (2.0 * h);
            assert!(
                (fd - g[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "parameter {i}: analytic {} vs numeric {fd}",
                g[i]
            );
        }
    }

    #[test]
    fn every_parameter_vector_is_a_stable_model() {
        // Stability by construction: arbitrary θ give A^kᵀP + PA^k ≼ −2εP.
        let problem = Problem {
            d: 3,
            k: 2,
            moments: Moments::new(&[1.0, 0.0, 0.0], &[0.0, 1.0, 0.0], &[0.5, 0.5], &[], 3, 2),
            margin: 0.01,
            ridge: 0.0,
            local_fit: 0.0,
        };
        let mut seed = 1u64;
        for _ in 0..200 {
            let th: Vec<f64> = (0..6 + 2 * 9)
                .map(|_| {
                    seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                    ((seed >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
                })
                .collect();
            let (p, a) = problem.unpack(&th);
            if p.clone().cholesky().is_none() {
                continue;
            }
            for ak in &a {
                let cond = ak.transpose() * &p + &p * ak + &p * 0.02;
                let max = SymmetricEigen::new(cond).eigenvalues.max();
                assert!(max <= 1e-9 * p.norm(), "condition {max}");
            }
        }
    }

    #[test]
    fn the_refined_model_is_stable_deterministic_and_fits_no_worse() {
        let demos = spiral(3);
        let plain = LpvTuning {
            refine_rounds: 0,
            schedule_scale: 1.0,
            ..LpvTuning::default()
        };
        let refined = LpvTuning {
            refine_rounds: 4,
            schedule_scale: 2.0,
            ..LpvTuning::default()
        };
        let a = learn_lpv(&demos, &opts(3), &refined, &mut |_| {}).unwrap();
        let b = learn_lpv(&demos, &opts(3), &refined, &mut |_| {}).unwrap();
        // Stable in the learned metric, every round being a stable model by construction.
        assert!(a.lyapunov_max_eig() < 0.0, "{}", a.lyapunov_max_eig());
        // No randomness beyond the seed: the same data and settings give the same model.
        assert_eq!(a.params, b.params);
        assert_eq!(a.training.lpv, Some(refined));
        // The kept round fits the training velocities at least as well as the first fit
        // under the same scheduling scale (rounds are compared by that error).
        let first = learn_lpv(
            &demos,
            &opts(3),
            &LpvTuning {
                refine_rounds: 0,
                ..refined
            },
            &mut |_| {},
        )
        .unwrap();
        assert!(
            a.training.train_vrmse <= first.training.train_vrmse * 1.05,
            "refined {} vs first {}",
            a.training.train_vrmse,
            first.training.train_vrmse
        );
        let p = learn_lpv(&demos, &opts(3), &plain, &mut |_| {}).unwrap();
        assert!(p.lyapunov_max_eig() < 0.0);
    }

    #[test]
    fn settings_written_before_the_refinement_load_as_the_unrefined_learner() {
        // Model files record their tuning; older ones lack the refinement's fields and
        // must keep meaning what they meant: no refinement, the fitted covariances.
        let old = r#"{"direction_feature":0.5,"margin":0.05,"ridge":0.0001,
            "local_fit":3.0,"speed_weight_gamma":0.5,"em_inits":1}"#;
        let t: LpvTuning = serde_json::from_str(old).unwrap();
        assert_eq!(t.refine_rounds, 0);
        assert_eq!(t.schedule_scale, 1.0);
        assert!(t.check().is_ok());
    }

    #[test]
    fn bad_settings_are_refused_naming_the_field() {
        type Edit = fn(&mut LpvTuning);
        let cases: [(Edit, &str); 7] = [
            (
                |t| t.refine_rounds = MAX_REFINE_ROUNDS + 1,
                "lpv.refine_rounds",
            ),
            (|t| t.schedule_scale = 0.0, "lpv.schedule_scale"),
            (|t| t.margin = 0.0, "lpv.margin"),
            (|t| t.direction_feature = -1.0, "lpv.direction_feature"),
            (|t| t.ridge = f64::NAN, "lpv.ridge"),
            (|t| t.local_fit = -0.1, "lpv.local_fit"),
            (|t| t.em_inits = 0, "lpv.em_inits"),
        ];
        for (edit, field) in cases {
            let mut t = LpvTuning::default();
            edit(&mut t);
            let err = learn_lpv(&spiral(1), &opts(1), &t, &mut |_| {}).unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
        }
    }
}
