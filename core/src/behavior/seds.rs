//! The SEDS optimisation problem (Khansari-Zadeh & Billard, IEEE T-RO 2011, eq. 5 and its
//! constraints) in an unconstrained parameterisation that is stable by construction.
//!
//! Per component k the free variables are: a prior logit w_k (π = softmax(w)); μ_k; the
//! Cholesky factor L_k of Σ_ξ^k with log-diagonal (Σ = L Lᵀ ≻ 0 always); and A^k written as
//! A = ½(S − Sᵀ) − (M Mᵀ + δ I) with S strictly lower (the skew part) and M lower
//! triangular, so A + Aᵀ = −2(M Mᵀ + δ I) ≼ −2δ I: every iterate, not just the optimum, is
//! globally asymptotically stable, and no constrained solver is needed. With the target at
//! the origin b^k = 0 and the conditional mean of ξ̇ given ξ in component k is A^k ξ, so
//! the joint Gaussian factorises as N(ξ; μ, Σ) · N(ξ̇; A ξ, Λ) (Λ, the conditional velocity
//! covariance, is free and only used by the likelihood objective; it is a Cholesky factor P
//! with log-diagonal too).
//!
//! Objectives (mean over the N samples): MSE ½|f̂(ξ_i) − ξ̇_i|² (the SEDS default), with
//! optional position-density, local-fit and direction terms (fields below), or the negative
//! log-likelihood of the joint mixture. Gradients are analytic; all are checked against
//! finite differences in the tests.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use super::params::MAX_COMPONENTS;
use super::LearnConfigError;

/// The regularisation of the SEDS fit, all in normalised units (positions and velocities
/// divided by their RMS). The defaults were chosen on the LASA protocol; the LASA benchmark
/// takes each as an option so that their effect can be measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SedsTuning {
    /// Stability margin δ: A + Aᵀ ≼ −2δ I. Large enough that convergence from far away
    /// takes a bounded time, small enough not to bias the fit.
    pub delta: f64,
    /// Variance floor of every Σ_ξ^k (see [`SedsProblem::sigma_floor`]).
    pub sigma_floor: f64,
    /// Weight of the position-density term of the MSE objective (see
    /// [`SedsProblem::density_weight`]).
    pub density_weight: f64,
    /// Exponent γ of the per-sample MSE weights (see `speed_weights`); 0 = plain MSE.
    pub speed_weight_gamma: f64,
    /// SEDS optimisations from different GMM initialisations; the lowest training cost wins.
    pub restarts: usize,
    /// Weight of the direction term 1 − cos(f̂, ξ̇) of the MSE objective (see
    /// [`SedsProblem::direction_weight`]); 0 = none. Absent in model files written before
    /// the term existed, which were learned without it.
    #[serde(default)]
    pub direction_weight: f64,
    /// Weight of the local-fit term Σ_k h_k ½|A^k ξ − ξ̇|² of the MSE objective (see
    /// [`SedsProblem::local_fit_weight`]); 0 = none. Absent in older model files.
    #[serde(default)]
    pub local_fit_weight: f64,
    /// EM runs per K from successive k-means++ draws, the best log-likelihood kept (see
    /// [`super::gmm::fit_best`]): makes the BIC choice of K and SEDS's starting point, and so the
    /// model, less dependent on the seed. Absent in older model files, which used one run.
    #[serde(default = "one")]
    pub em_inits: usize,
    /// Start EM from SEDS's time-based partition (each component one phase of the motion,
    /// [`super::gmm::time_partition`]) instead of k-means++: deterministic, so the model no longer
    /// depends on the seed. Absent in older model files, which used k-means++.
    #[serde(default)]
    pub time_based_init: bool,
}

/// Most EM runs per K [`SedsTuning::check`] accepts: each costs a full EM, and beyond this
/// the choice of K no longer changes (scikit-learn's n_init is 1 to 10 in practice).
pub const MAX_EM_INITS: usize = 100;

impl SedsTuning {
    /// Refuses settings that cannot give a model, naming the field (`tuning.…`), before
    /// any data is touched. Nothing is clamped: before this check, zero restarts or EM
    /// runs silently became one.
    pub fn check(&self) -> Result<(), LearnConfigError> {
        if !(self.delta.is_finite() && self.delta > 0.0) {
            return Err(LearnConfigError::new(
                "tuning.delta",
                format!(
                    "the stability margin must be positive and finite, got {} (with 0, \
                     A + Aᵀ may become singular and the finished model be refused as unstable)",
                    self.delta
                ),
            ));
        }
        for (field, value) in [
            ("tuning.sigma_floor", self.sigma_floor),
            ("tuning.density_weight", self.density_weight),
            ("tuning.speed_weight_gamma", self.speed_weight_gamma),
            ("tuning.direction_weight", self.direction_weight),
            ("tuning.local_fit_weight", self.local_fit_weight),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(LearnConfigError::new(
                    field,
                    format!("must be finite and ≥ 0, got {value}"),
                ));
            }
        }
        if self.restarts == 0 {
            return Err(LearnConfigError::new(
                "tuning.restarts",
                "must be at least 1 (the first start is the BIC winner)",
            ));
        }
        if !(1..=MAX_EM_INITS).contains(&self.em_inits) {
            return Err(LearnConfigError::new(
                "tuning.em_inits",
                format!("must be in 1..={MAX_EM_INITS}, got {}", self.em_inits),
            ));
        }
        Ok(())
    }
}

/// Serde default of [`SedsTuning::em_inits`] for model files written before it existed.
fn one() -> usize {
    1
}

impl Default for SedsTuning {
    fn default() -> Self {
        Self {
            delta: 1e-2,
            sigma_floor: 0.05,
            density_weight: 1e-2,
            speed_weight_gamma: 0.5,
            restarts: 1,
            direction_weight: 0.0,
            // Chosen on validation splits of the LASA training demos (BENCHMARKS.md, how the local-fit weight was chosen).
            local_fit_weight: 0.03,
            em_inits: 1,
            time_based_init: false,
        }
    }
}

/// Which cost SEDS minimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cost {
    Mse,
    Likelihood,
}

/// Training data (normalised units) and the structure of θ.
#[derive(Debug, Clone)]
pub struct SedsProblem {
    pub dim: usize,
    pub k: usize,
    pub cost: Cost,
    /// Positions, stride `dim`.
    pub x: Vec<f64>,
    /// Velocities, stride `dim`.
    pub v: Vec<f64>,
    /// The stability margin δ: A + Aᵀ ≼ −2δ I.
    pub delta: f64,
    /// Weight λ of the position-density term added to the MSE objective: λ times the mean
    /// negative log-likelihood of the positions under Σ π_k N(ξ; μ_k, Σ_k). Without it the
    /// MSE leaves the Gaussians free to drift off the data and to degenerate, which does not
    /// change the fit on the demonstrations but ruins the field between and beyond them.
    pub density_weight: f64,
    /// Variance added to every Σ_ξ^k (Σ = L Lᵀ + floor·I): the Gaussians cannot become
    /// thinner than the spread of the demonstrations justifies, which keeps the switching
    /// between components smooth off the demonstrated paths, where new motions start.
    pub sigma_floor: f64,
    /// Per-sample weights of the MSE term (empty: all 1).
    pub weights: Vec<f64>,
    /// Weight of the direction term added to the MSE objective: the mean over the moving
    /// samples of 1 − cos(f̂(ξ_i), ξ̇_i), the LASA direction error ė itself (with |f̂|
    /// smoothed by [`DIRECTION_EPS`] so the term stays differentiable at f̂ = 0). The MSE
    /// is dominated by the fast middle of each motion; ė weighs every sample alike, so
    /// the slow starts and ends, where held-out motions begin, count as much as the rest.
    pub direction_weight: f64,
    /// Weight μ of the local-fit term added to the MSE objective: μ times the mean over
    /// the samples of Σ_k h_k(ξ_i) ½|A^k ξ_i − ξ̇_i|², i.e. every component must fit the
    /// samples it is responsible for, not only the mixture. The plain MSE lets two
    /// overlapping components with large, opposite rotations cancel on the
    /// demonstrations; a little away from them the balance tips and the field turns
    /// fast and wrong, which is where held-out motions start (Σ_k h_k|y_k − ξ̇|² =
    /// |f̂ − ξ̇|² + Σ_k h_k|y_k − f̂|², so the term penalises that disagreement).
    pub local_fit_weight: f64,
}

/// Smoothing of |f̂| in the direction term: cos is computed as f̂·v̂ / sqrt(|f̂|² + ε²)
/// (normalised units, where the RMS speed is 1), so its gradient is bounded near f̂ = 0.
pub const DIRECTION_EPS: f64 = 1e-2;

/// One component in natural form (row-major d×d matrices).
#[derive(Debug, Clone, PartialEq)]
pub struct NaturalComponent {
    pub prior: f64,
    pub mu: Vec<f64>,
    pub sigma: Vec<f64>,
    pub a: Vec<f64>,
    /// Conditional velocity covariance Λ (likelihood objective).
    pub lambda: Vec<f64>,
}

fn tri(d: usize) -> usize {
    d * (d + 1) / 2
}

impl SedsProblem {
    /// Length of θ for one component.
    pub fn per_component(&self) -> usize {
        let d = self.dim;
        1 + d + tri(d) + d * (d - 1) / 2 + tri(d) + tri(d)
    }

    /// Length of θ.
    pub fn len(&self) -> usize {
        self.k * self.per_component()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn samples(&self) -> usize {
        self.x.len() / self.dim
    }

    /// θ from natural parameters. `a` must satisfy A + Aᵀ ≺ −2δ I (callers project first);
    /// `sigma` and `lambda` must be positive definite.
    pub fn pack(&self, comps: &[NaturalComponent]) -> Option<Vec<f64>> {
        let d = self.dim;
        let mut th = Vec::with_capacity(self.len());
        for c in comps {
            th.push(c.prior.max(1e-300).ln());
            th.extend_from_slice(&c.mu);
            let mut reduced = c.sigma.clone();
            (0..d).for_each(|i| reduced[i * d + i] -= self.sigma_floor);
            if super::linalg::cholesky(&reduced, d).is_some() {
                push_log_chol(&mut th, &reduced, d)?;
            } else {
                push_log_chol(&mut th, &c.sigma, d)?;
            }
            for i in 0..d {
                for j in 0..i {
                    th.push(c.a[i * d + j] - c.a[j * d + i]);
                }
            }
            // −(A + Aᵀ)/2 − δI = M Mᵀ.
            let mut s = vec![0.0; d * d];
            for i in 0..d {
                for j in 0..d {
                    s[i * d + j] = -0.5 * (c.a[i * d + j] + c.a[j * d + i])
                        - if i == j { self.delta } else { 0.0 };
                }
            }
            let m = super::linalg::cholesky(&s, d)?;
            for i in 0..d {
                for j in 0..=i {
                    th.push(m[i * d + j]);
                }
            }
            push_log_chol(&mut th, &c.lambda, d)?;
        }
        Some(th)
    }

    /// Natural parameters from θ.
    pub fn unpack(&self, th: &[f64]) -> Vec<NaturalComponent> {
        let d = self.dim;
        let pc = self.per_component();
        let wmax = (0..self.k)
            .map(|c| th[c * pc])
            .fold(f64::NEG_INFINITY, f64::max);
        let z: f64 = (0..self.k).map(|c| (th[c * pc] - wmax).exp()).sum();
        (0..self.k)
            .map(|c| {
                let t = &th[c * pc..(c + 1) * pc];
                let prior = (t[0] - wmax).exp() / z;
                let mu = t[1..1 + d].to_vec();
                let mut o = 1 + d;
                let l = read_log_chol(&t[o..], d);
                o += tri(d);
                let mut sigma = super::linalg::matmul_t(&l, &l, d);
                (0..d).for_each(|i| sigma[i * d + i] += self.sigma_floor);
                let mut a = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..i {
                        a[i * d + j] += 0.5 * t[o];
                        a[j * d + i] -= 0.5 * t[o];
                        o += 1;
                    }
                }
                let mut m = vec![0.0; d * d];
                for i in 0..d {
                    for j in 0..=i {
                        m[i * d + j] = t[o];
                        o += 1;
                    }
                }
                let mmt = super::linalg::matmul_t(&m, &m, d);
                for i in 0..d {
                    for j in 0..d {
                        a[i * d + j] -= mmt[i * d + j] + if i == j { self.delta } else { 0.0 };
                    }
                }
                let p = read_log_chol(&t[o..], d);
                let lambda = super::linalg::matmul_t(&p, &p, d);
                NaturalComponent {
                    prior,
                    mu,
                    sigma,
                    a,
                    lambda,
                }
            })
            .collect()
    }

    /// Cost at θ; writes ∂cost/∂θ into `grad`.
    pub fn cost_grad(&self, th: &[f64], grad: &mut [f64]) -> f64 {
        match self.dim {
            2 => self.eval::<2>(th, grad),
            _ => self.eval::<3>(th, grad),
        }
    }

    fn eval<const D: usize>(&self, th: &[f64], grad: &mut [f64]) -> f64 {
        let k = self.k;
        let pc = self.per_component();
        let lik = self.cost == Cost::Likelihood;
        let lambda = self.density_weight;
        let dir_w = self.direction_weight;
        let local_w = self.local_fit_weight;
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        // Unpack into fixed-size form.
        let wmax = (0..k).map(|c| th[c * pc]).fold(f64::NEG_INFINITY, f64::max);
        let log_z = (0..k).map(|c| (th[c * pc] - wmax).exp()).sum::<f64>().ln() + wmax;
        let mut comps: Vec<Fixed<D>> = Vec::with_capacity(k);
        for c in 0..k {
            comps.push(Fixed::<D>::from_theta(
                &th[c * pc..(c + 1) * pc],
                log_z,
                self.delta,
                self.sigma_floor,
            ));
        }
        let mut acc: Vec<Acc<D>> = vec![Acc::<D>::default(); k];
        let n = self.samples();
        let mut cost = 0.0;
        let mut l = [0.0f64; MAX_COMPONENTS];
        let mut y = [[0.0f64; D]; MAX_COMPONENTS];
        let mut u = [[0.0f64; D]; MAX_COMPONENTS];
        let mut w = [[0.0f64; D]; MAX_COMPONENTS];
        let mut e_loc = [0.0f64; MAX_COMPONENTS];
        for i in 0..n {
            let x: [f64; D] = std::array::from_fn(|a| self.x[i * D + a]);
            let v: [f64; D] = std::array::from_fn(|a| self.v[i * D + a]);
            let mut lmax = f64::NEG_INFINITY;
            for (c, f) in comps.iter().enumerate() {
                let r: [f64; D] = std::array::from_fn(|a| x[a] - f.mu[a]);
                let z = lower_mul(&f.linv, &r);
                u[c] = lower_t_mul(&f.linv, &z);
                let mut lc = f.log_weight - 0.5 * norm2(&z);
                y[c] = mat_mul(&f.a, &x);
                if lik {
                    let e: [f64; D] = std::array::from_fn(|a| v[a] - y[c][a]);
                    let ze = lower_mul(&f.pinv, &e);
                    w[c] = lower_t_mul(&f.pinv, &ze);
                    lc += -0.5 * f.log_det_lambda - 0.5 * norm2(&ze) - D as f64 * ln2pi;
                }
                l[c] = lc;
                lmax = lmax.max(lc);
            }
            let mut s = 0.0;
            for lc in l[..k].iter_mut() {
                *lc = (*lc - lmax).exp();
                s += *lc;
            }
            let inv_s = 1.0 / s;
            if lik {
                cost -= lmax + s.ln();
                for c in 0..k {
                    let cc = -l[c] * inv_s;
                    let a = &mut acc[c];
                    a.add_common(cc, &u[c]);
                    for p in 0..D {
                        for q in 0..D {
                            a.g_a[p][q] += cc * w[c][p] * x[q];
                            a.ww[p][q] += cc * w[c][p] * w[c][q];
                        }
                    }
                }
            } else {
                let mut fx = [0.0f64; D];
                for c in 0..k {
                    let h = l[c] * inv_s;
                    l[c] = h;
                    for a in 0..D {
                        fx[a] += h * y[c][a];
                    }
                }
                let wi = self.weights.get(i).copied().unwrap_or(1.0);
                let mut g: [f64; D] = std::array::from_fn(|a| wi * (fx[a] - v[a]));
                cost += 0.5 * norm2(&g) / wi.max(f64::MIN_POSITIVE) - lambda * (lmax + s.ln());
                if dir_w > 0.0 {
                    let vn = norm2(&v).sqrt();
                    if vn > 1e-12 {
                        // c = f̂·v̂ / r, r = sqrt(|f̂|² + ε²); ∂c/∂f̂ = v̂/r − c f̂/r².
                        let r2 = norm2(&fx) + DIRECTION_EPS * DIRECTION_EPS;
                        let r = r2.sqrt();
                        let c = (0..D).map(|a| fx[a] * v[a]).sum::<f64>() / (vn * r);
                        cost += dir_w * (1.0 - c);
                        for a in 0..D {
                            g[a] -= dir_w * (v[a] / (vn * r) - c * fx[a] / r2);
                        }
                    }
                }
                // Local-fit term: μ Σ_k h_k ½ w_i |A^k ξ_i − ξ̇_i|², its mean over components
                // e_bar; ∂/∂l_c = μ h_c (e_c − e_bar), ∂/∂y_c = μ h_c w_i (y_c − ξ̇).
                let mut e_bar = 0.0;
                if local_w > 0.0 {
                    for c in 0..k {
                        let e: [f64; D] = std::array::from_fn(|a| y[c][a] - v[a]);
                        e_loc[c] = 0.5 * wi * norm2(&e);
                        e_bar += l[c] * e_loc[c];
                    }
                    cost += local_w * e_bar;
                }
                for c in 0..k {
                    let h = l[c];
                    let mut cc =
                        h * ((0..D).map(|a| g[a] * (y[c][a] - fx[a])).sum::<f64>() - lambda);
                    if local_w > 0.0 {
                        cc += local_w * h * (e_loc[c] - e_bar);
                    }
                    let a = &mut acc[c];
                    a.add_common(cc, &u[c]);
                    for p in 0..D {
                        let mut dy = h * g[p];
                        if local_w > 0.0 {
                            dy += local_w * h * wi * (y[c][p] - v[p]);
                        }
                        for q in 0..D {
                            a.g_a[p][q] += dy * x[q];
                        }
                    }
                }
            }
        }
        let inv_n = 1.0 / n as f64;
        let total_c: f64 = acc.iter().map(|a| a.c).sum();
        for (c, (f, a)) in comps.iter().zip(&acc).enumerate() {
            let g = &mut grad[c * pc..(c + 1) * pc];
            g[0] = (a.c - f.prior * total_c) * inv_n;
            for p in 0..D {
                g[1 + p] = a.cu[p] * inv_n;
            }
            let mut o = 1 + D;
            // ∂/∂Σ = ½(Σ c u uᵀ − (Σ c) Σ⁻¹); ∂/∂L = 2 (∂/∂Σ) L.
            let gs: [[f64; D]; D] = std::array::from_fn(|p| {
                std::array::from_fn(|q| 0.5 * (a.uu[p][q] - a.c * f.sinv[p][q]))
            });
            o += write_chol_grad(&mut g[o..], &gs, &f.l_param, inv_n);
            for p in 0..D {
                for q in 0..p {
                    g[o] = 0.5 * (a.g_a[p][q] - a.g_a[q][p]) * inv_n;
                    o += 1;
                }
            }
            // ∂/∂M = −(G + Gᵀ) M.
            for p in 0..D {
                for q in 0..=p {
                    let mut s = 0.0;
                    for r in 0..D {
                        s -= (a.g_a[p][r] + a.g_a[r][p]) * f.m[r][q];
                    }
                    g[o] = s * inv_n;
                    o += 1;
                }
            }
            if lik {
                let gl: [[f64; D]; D] = std::array::from_fn(|p| {
                    std::array::from_fn(|q| 0.5 * (a.ww[p][q] - a.c * f.lambda_inv[p][q]))
                });
                write_chol_grad(&mut g[o..], &gl, &f.p, inv_n);
            } else {
                g[o..o + tri(D)].iter_mut().for_each(|v| *v = 0.0);
            }
        }
        cost * inv_n
    }
}

fn push_log_chol(th: &mut Vec<f64>, s: &[f64], d: usize) -> Option<()> {
    let l = super::linalg::cholesky(s, d)?;
    for i in 0..d {
        for j in 0..=i {
            th.push(if i == j {
                l[i * d + i].ln()
            } else {
                l[i * d + j]
            });
        }
    }
    Some(())
}

fn read_log_chol(t: &[f64], d: usize) -> Vec<f64> {
    let mut l = vec![0.0; d * d];
    let mut o = 0;
    for i in 0..d {
        for j in 0..=i {
            l[i * d + j] = if i == j { t[o].exp() } else { t[o] };
            o += 1;
        }
    }
    l
}

/// Writes ∂/∂(log-Cholesky entries) given ∂/∂(covariance) `gs` (symmetric) and the factor.
fn write_chol_grad<const D: usize>(
    out: &mut [f64],
    gs: &[[f64; D]; D],
    l: &[[f64; D]; D],
    scale: f64,
) -> usize {
    let mut o = 0;
    for p in 0..D {
        for q in 0..=p {
            let mut s = 0.0;
            for r in 0..D {
                s += 2.0 * gs[p][r] * l[r][q];
            }
            if p == q {
                s *= l[p][p];
            }
            out[o] = s * scale;
            o += 1;
        }
    }
    o
}

#[derive(Debug, Clone, Copy)]
struct Acc<const D: usize> {
    c: f64,
    cu: [f64; D],
    uu: [[f64; D]; D],
    g_a: [[f64; D]; D],
    ww: [[f64; D]; D],
}

impl<const D: usize> Default for Acc<D> {
    fn default() -> Self {
        Self {
            c: 0.0,
            cu: [0.0; D],
            uu: [[0.0; D]; D],
            g_a: [[0.0; D]; D],
            ww: [[0.0; D]; D],
        }
    }
}

impl<const D: usize> Acc<D> {
    #[inline]
    fn add_common(&mut self, c: f64, u: &[f64; D]) {
        self.c += c;
        for p in 0..D {
            let cu = c * u[p];
            self.cu[p] += cu;
            for q in 0..D {
                self.uu[p][q] += cu * u[q];
            }
        }
    }
}

/// A component unpacked for the inner loop.
struct Fixed<const D: usize> {
    prior: f64,
    log_weight: f64,
    mu: [f64; D],
    /// The free factor: Σ = L Lᵀ + floor·I.
    l_param: [[f64; D]; D],
    linv: [[f64; D]; D],
    sinv: [[f64; D]; D],
    a: [[f64; D]; D],
    m: [[f64; D]; D],
    p: [[f64; D]; D],
    pinv: [[f64; D]; D],
    lambda_inv: [[f64; D]; D],
    log_det_lambda: f64,
}

impl<const D: usize> Fixed<D> {
    fn from_theta(t: &[f64], log_z: f64, delta: f64, floor: f64) -> Self {
        let log_prior = t[0] - log_z;
        let mu: [f64; D] = std::array::from_fn(|a| t[1 + a]);
        let mut o = 1 + D;
        let l_param = read_fixed_log_chol::<D>(&t[o..]);
        let sigma: [[f64; D]; D] = std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                (0..D).map(|r| l_param[i][r] * l_param[j][r]).sum::<f64>()
                    + if i == j { floor } else { 0.0 }
            })
        });
        let l = cholesky_fixed(&sigma);
        o += tri(D);
        let mut a = [[0.0; D]; D];
        for i in 0..D {
            for j in 0..i {
                a[i][j] += 0.5 * t[o];
                a[j][i] -= 0.5 * t[o];
                o += 1;
            }
        }
        let mut m = [[0.0; D]; D];
        for i in 0..D {
            for j in 0..=i {
                m[i][j] = t[o];
                o += 1;
            }
        }
        for i in 0..D {
            for j in 0..D {
                let mm: f64 = (0..D).map(|r| m[i][r] * m[j][r]).sum();
                a[i][j] -= mm + if i == j { delta } else { 0.0 };
            }
        }
        let p = read_fixed_log_chol::<D>(&t[o..]);
        let linv = lower_inv(&l);
        let pinv = lower_inv(&p);
        let log_det_sigma: f64 = (0..D).map(|i| 2.0 * l[i][i].ln()).sum();
        let log_det_lambda: f64 = (0..D).map(|i| 2.0 * p[i][i].ln()).sum();
        let ln2pi = (2.0 * std::f64::consts::PI).ln();
        Self {
            prior: log_prior.exp(),
            log_weight: log_prior - 0.5 * log_det_sigma - 0.5 * D as f64 * ln2pi,
            mu,
            l_param,
            sinv: gram_t(&linv),
            linv,
            a,
            m,
            p,
            lambda_inv: gram_t(&pinv),
            pinv,
            log_det_lambda,
        }
    }
}

/// Cholesky factor of an SPD matrix (Σ = L Lᵀ + floor·I with floor ≥ 0 and a factor with
/// positive diagonal is SPD, so the square roots are of positive numbers; a rounding-level
/// non-positive pivot is floored rather than failing). The crate's one factorisation, on the
/// array's flat view: called once per component per cost evaluation, not per sample.
fn cholesky_fixed<const D: usize>(a: &[[f64; D]; D]) -> [[f64; D]; D] {
    let mut l = [[0.0; D]; D];
    super::linalg::cholesky_floored_into(a.as_flattened(), D, l.as_flattened_mut());
    l
}

fn read_fixed_log_chol<const D: usize>(t: &[f64]) -> [[f64; D]; D] {
    let mut l = [[0.0; D]; D];
    let mut o = 0;
    for i in 0..D {
        for j in 0..=i {
            l[i][j] = if i == j { t[o].exp() } else { t[o] };
            o += 1;
        }
    }
    l
}

/// Inverse of a lower-triangular factor, through [`super::linalg::lower_inverse_into`].
fn lower_inv<const D: usize>(l: &[[f64; D]; D]) -> [[f64; D]; D] {
    let mut inv = [[0.0; D]; D];
    super::linalg::lower_inverse_into(l.as_flattened(), D, inv.as_flattened_mut());
    inv
}

/// Lᵀ L for a lower-triangular inverse factor: (L Lᵀ)⁻¹ = L⁻ᵀ L⁻¹.
fn gram_t<const D: usize>(li: &[[f64; D]; D]) -> [[f64; D]; D] {
    std::array::from_fn(|p| std::array::from_fn(|q| (0..D).map(|r| li[r][p] * li[r][q]).sum()))
}

#[inline]
fn lower_mul<const D: usize>(l: &[[f64; D]; D], r: &[f64; D]) -> [f64; D] {
    std::array::from_fn(|a| (0..=a).map(|b| l[a][b] * r[b]).sum())
}

#[inline]
fn lower_t_mul<const D: usize>(l: &[[f64; D]; D], z: &[f64; D]) -> [f64; D] {
    std::array::from_fn(|a| (a..D).map(|b| l[b][a] * z[b]).sum())
}

#[inline]
fn mat_mul<const D: usize>(a: &[[f64; D]; D], x: &[f64; D]) -> [f64; D] {
    std::array::from_fn(|p| (0..D).map(|q| a[p][q] * x[q]).sum())
}

#[inline]
fn norm2<const D: usize>(v: &[f64; D]) -> f64 {
    v.iter().map(|x| x * x).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn problem(dim: usize, k: usize, cost: Cost, seed: u64) -> (SedsProblem, Vec<f64>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = 40;
        let x: Vec<f64> = (0..n * dim).map(|_| rng.gen_range(-1.5..1.5)).collect();
        let v: Vec<f64> = (0..n * dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let p = SedsProblem {
            dim,
            k,
            cost,
            x,
            v,
            delta: 1e-3,
            density_weight: 0.05,
            sigma_floor: 0.02,
            weights: (0..n).map(|i| 0.5 + (i % 3) as f64).collect(),
            direction_weight: 0.3,
            local_fit_weight: 0.4,
        };
        let th: Vec<f64> = (0..p.len()).map(|_| rng.gen_range(-0.6..0.6)).collect();
        (p, th)
    }

    fn check_gradient(dim: usize, k: usize, cost: Cost) {
        let (p, th) = problem(dim, k, cost, 3 + dim as u64 * 10 + k as u64);
        let mut g = vec![0.0; p.len()];
        let f0 = p.cost_grad(&th, &mut g);
        assert!(f0.is_finite());
        let mut scratch = vec![0.0; p.len()];
        for j in 0..p.len() {
            let h = 1e-6;
            let mut tp = th.clone();
            tp[j] += h;
            let fp = p.cost_grad(&tp, &mut scratch);
            tp[j] -= 2.0 * h;
            let fm = p.cost_grad(&tp, &mut scratch);
            let fd = (fp - fm) / (2.0 * h);
            let tol = 1e-6 * (1.0 + fd.abs().max(g[j].abs()));
            assert!(
                (fd - g[j]).abs() < tol,
                "{cost:?} d={dim} k={k} θ[{j}]: analytic {} vs finite difference {fd}",
                g[j]
            );
        }
    }

    #[test]
    fn mse_gradient_matches_finite_differences() {
        check_gradient(2, 3, Cost::Mse);
        check_gradient(3, 2, Cost::Mse);
    }

    #[test]
    fn likelihood_gradient_matches_finite_differences() {
        check_gradient(2, 3, Cost::Likelihood);
        check_gradient(3, 2, Cost::Likelihood);
    }

    /// Two identical Gaussians with A = −I ± R (R a large rotation) reproduce ξ̇ = −ξ exactly
    /// as a mixture, so the MSE cannot tell them from A = −I; the local-fit term charges
    /// them μ·mean ½|R ξ|² and charges A = −I nothing.
    #[test]
    fn local_fit_term_charges_cancelling_components_only() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 50;
        let x: Vec<f64> = (0..n * 2).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let v: Vec<f64> = x.iter().map(|a| -a).collect();
        let mut p = SedsProblem {
            dim: 2,
            k: 2,
            cost: Cost::Mse,
            x: x.clone(),
            v,
            delta: 1e-3,
            density_weight: 0.0,
            sigma_floor: 0.0,
            weights: Vec::new(),
            direction_weight: 0.0,
            local_fit_weight: 0.0,
        };
        let comp = |r: f64| NaturalComponent {
            prior: 0.5,
            mu: vec![0.0, 0.0],
            sigma: vec![1.0, 0.0, 0.0, 1.0],
            a: vec![-1.0, -r, r, -1.0],
            lambda: vec![1.0, 0.0, 0.0, 1.0],
        };
        let r = 3.0;
        let cancelling = p.pack(&[comp(r), comp(-r)]).unwrap();
        let agreeing = p.pack(&[comp(0.0), comp(0.0)]).unwrap();
        let mut g = vec![0.0; p.len()];
        let mse_c = p.cost_grad(&cancelling, &mut g);
        let mse_a = p.cost_grad(&agreeing, &mut g);
        assert!(
            mse_c.abs() < 1e-12 && mse_a.abs() < 1e-12,
            "{mse_c} {mse_a}"
        );
        p.local_fit_weight = 0.5;
        let expected: f64 = x
            .chunks(2)
            .map(|c| 0.5 * r * r * (c[0] * c[0] + c[1] * c[1]))
            .sum::<f64>()
            / n as f64;
        let local_c = p.cost_grad(&cancelling, &mut g);
        let local_a = p.cost_grad(&agreeing, &mut g);
        assert!(
            (local_c - 0.5 * expected).abs() < 1e-9,
            "{local_c} vs {}",
            0.5 * expected
        );
        assert!(local_a.abs() < 1e-12, "{local_a}");
    }

    #[test]
    fn every_theta_is_stable_and_pack_round_trips() {
        for seed in 0..20 {
            let (p, th) = problem(3, 3, Cost::Mse, seed);
            let comps = p.unpack(&th);
            for c in &comps {
                let s = nalgebra::DMatrix::from_row_slice(3, 3, &c.a);
                let sym = &s + s.transpose();
                let eig = nalgebra::SymmetricEigen::new(sym).eigenvalues.max();
                assert!(eig <= -2.0 * p.delta + 1e-12, "{eig}");
            }
            let back = p.unpack(&p.pack(&comps).unwrap());
            for (a, b) in comps.iter().zip(&back) {
                for (x, y) in a.a.iter().zip(&b.a) {
                    assert!((x - y).abs() < 1e-9);
                }
                for (x, y) in a.sigma.iter().zip(&b.sigma) {
                    assert!((x - y).abs() < 1e-9);
                }
                assert!((a.prior - b.prior).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn tuning_of_older_model_files_reads_as_one_kmeans_start() {
        // Written before em_inits and time_based_init existed: those models were learned
        // with one k-means++ EM run, which is what the defaults of the missing fields say.
        let old = r#"{"delta":0.01,"sigma_floor":0.05,"density_weight":0.01,
            "speed_weight_gamma":0.5,"restarts":1,"local_fit_weight":0.03}"#;
        let t: SedsTuning = serde_json::from_str(old).unwrap();
        assert_eq!(t.em_inits, 1);
        assert!(!t.time_based_init);
        assert_eq!(t, SedsTuning::default());
        let round: SedsTuning = serde_json::from_str(&serde_json::to_string(&t).unwrap()).unwrap();
        assert_eq!(round, t);
    }
}
