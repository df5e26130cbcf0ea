//! Gaussian mixture on the joint [ξ, ξ̇] by EM (Dempster et al. 1977) with covariance
//! regularisation, and the BIC used to choose K. This is SEDS's initial guess; SEDS then
//! re-optimises the parameters under its stability constraints.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use rand::Rng;

use super::kmeans::kmeans;
use super::linalg::{cholesky, log_det_from_cholesky, lower_inverse};
use super::BehaviorError;

/// A fitted mixture in `dim` dimensions; covariances row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Gmm {
    pub dim: usize,
    pub priors: Vec<f64>,
    pub means: Vec<Vec<f64>>,
    pub covs: Vec<Vec<f64>>,
}

/// The outcome of EM.
#[derive(Debug, Clone)]
pub struct GmmFit {
    pub gmm: Gmm,
    /// Total log-likelihood of the data.
    pub log_likelihood: f64,
    pub iterations: usize,
}

/// EM settings.
#[derive(Debug, Clone, Copy)]
pub struct EmOptions {
    pub max_iterations: usize,
    /// Stop when the mean log-likelihood per sample improves by less than this.
    pub tolerance: f64,
    /// Added to every covariance diagonal each M-step (data units squared) so that no
    /// component collapses onto a few collinear samples.
    pub regularization: f64,
}

impl Default for EmOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-6,
            regularization: 1e-4,
        }
    }
}

/// Free parameters of a K-component full-covariance mixture in `dim` dimensions.
pub fn parameter_count(k: usize, dim: usize) -> usize {
    k * (dim + dim * (dim + 1) / 2) + k - 1
}

/// Bayesian information criterion: −2 ln L + p ln N (lower is better).
pub fn bic(log_likelihood: f64, k: usize, dim: usize, samples: usize) -> f64 {
    -2.0 * log_likelihood + parameter_count(k, dim) as f64 * (samples as f64).ln()
}

/// Fails with a clear error when `k` components cannot be estimated from `samples` rows:
/// more free parameters than scalar observations leaves the mixture undetermined.
pub fn check_supported(k: usize, dim: usize, samples: usize) -> Result<(), BehaviorError> {
    let parameters = parameter_count(k, dim);
    let needed = parameters.div_ceil(dim).max(k * (dim + 1));
    if k == 0 || samples < needed {
        return Err(BehaviorError::TooManyComponents {
            components: k,
            samples,
            parameters,
            needed,
        });
    }
    Ok(())
}

/// Precomputed log-density terms of one component.
struct Precomp {
    log_norm: f64,
    inv_chol: Vec<f64>,
}

fn precompute(g: &Gmm) -> Result<Vec<Precomp>, BehaviorError> {
    let d = g.dim;
    let c0 = -0.5 * d as f64 * (2.0 * std::f64::consts::PI).ln();
    g.covs
        .iter()
        .zip(&g.priors)
        .map(|(cov, &p)| {
            let l = cholesky(cov, d).ok_or_else(|| BehaviorError::Learning {
                reason: "EM produced a covariance that is not positive definite".into(),
            })?;
            Ok(Precomp {
                log_norm: p.ln() + c0 - 0.5 * log_det_from_cholesky(&l, d),
                inv_chol: lower_inverse(&l, d),
            })
        })
        .collect()
}

/// Largest dimension EM runs in: SEDS's joint [ξ, ξ̇] and LPV-DS's clustering features of
/// 3-D motion have 6; the EM steps keep per-sample work in stack arrays of this size.
pub const MAX_EM_DIM: usize = 8;

/// Fills `resp` (N×K) with responsibilities; returns the total log-likelihood.
///
/// Why the dispatch on `d`: EM's two steps are most of learning's time (BIC runs EM for
/// every K), and with `d` a constant the compiler unrolls the per-sample loops. The body is
/// one function ([`e_step_in`]) for every `d`.
fn e_step(g: &Gmm, data: &[f64], resp: &mut [f64]) -> Result<f64, BehaviorError> {
    match g.dim {
        2 => e_step_in(g, data, resp, 2),
        3 => e_step_in(g, data, resp, 3),
        4 => e_step_in(g, data, resp, 4),
        6 => e_step_in(g, data, resp, 6),
        d => e_step_in(g, data, resp, d),
    }
}

#[inline(always)]
fn e_step_in(g: &Gmm, data: &[f64], resp: &mut [f64], d: usize) -> Result<f64, BehaviorError> {
    if d == 0 || d > MAX_EM_DIM {
        return Err(BehaviorError::Learning {
            reason: format!("EM supports 1 to {MAX_EM_DIM} dimensions, got {d}"),
        });
    }
    let k = g.priors.len();
    let pre = precompute(g)?;
    let n = data.len() / d;
    let mut ll = 0.0;
    let mut r = [0.0f64; MAX_EM_DIM];
    for (x, row) in data.chunks_exact(d).zip(resp.chunks_exact_mut(k)).take(n) {
        let mut max = f64::NEG_INFINITY;
        for ((out, mean), p) in row.iter_mut().zip(&g.means).zip(&pre) {
            for j in 0..d {
                r[j] = x[j] - mean[j];
            }
            let li = &p.inv_chol[..d * d];
            let mut q = 0.0;
            for a in 0..d {
                let z: f64 = (0..=a).map(|b| li[a * d + b] * r[b]).sum();
                q += z * z;
            }
            *out = p.log_norm - 0.5 * q;
            max = max.max(*out);
        }
        let mut s = 0.0;
        for v in row.iter_mut() {
            *v = (*v - max).exp();
            s += *v;
        }
        for v in row.iter_mut() {
            *v /= s;
        }
        ll += max + s.ln();
    }
    Ok(ll)
}

/// The M-step: priors, means and covariances (plus `reg` on the diagonal) of the rows of
/// `data` weighted by `resp` (N×K). Also the LPV-DS refinement's M-step on positions.
/// Dispatched on `d` for the reason given at [`e_step`]; `d` above [`MAX_EM_DIM`] takes the
/// same body without the unrolling.
pub(crate) fn m_step(data: &[f64], resp: &[f64], k: usize, d: usize, reg: f64) -> Gmm {
    match d {
        2 => m_step_in(data, resp, k, 2, reg),
        3 => m_step_in(data, resp, k, 3, reg),
        4 => m_step_in(data, resp, k, 4, reg),
        6 => m_step_in(data, resp, k, 6, reg),
        d => m_step_in(data, resp, k, d, reg),
    }
}

/// One component at a time, so its sums stay in registers; per component the samples are
/// summed in the order of the rows, as before, so the result is the same to the bit. A
/// sample whose responsibility is exactly zero (its density underflowed, as it does for
/// most samples of a far component) is skipped: adding zero changes no sum.
#[inline(always)]
fn m_step_in(data: &[f64], resp: &[f64], k: usize, d: usize, reg: f64) -> Gmm {
    let n = data.len() / d;
    let mut priors = vec![0.0; k];
    let mut means = vec![vec![0.0; d]; k];
    let mut covs = vec![vec![0.0; d * d]; k];
    let rows = || data.chunks_exact(d).take(n).enumerate();
    for c in 0..k {
        let mean = &mut means[c];
        let mut nk = 0.0;
        for (i, x) in rows() {
            let w = resp[i * k + c];
            nk += w;
            for j in 0..d {
                mean[j] += w * x[j];
            }
        }
        priors[c] = nk;
        let nk = nk.max(1e-300);
        mean.iter_mut().for_each(|m| *m /= nk);
        let cov = &mut covs[c];
        for (i, x) in rows() {
            let w = resp[i * k + c];
            if w == 0.0 {
                continue;
            }
            for a in 0..d {
                let ra = x[a] - mean[a];
                for b in 0..=a {
                    cov[a * d + b] += w * ra * (x[b] - mean[b]);
                }
            }
        }
        for a in 0..d {
            for b in 0..=a {
                let v = cov[a * d + b] / nk + if a == b { reg } else { 0.0 };
                cov[a * d + b] = v;
                cov[b * d + a] = v;
            }
        }
        // Keep a starved component alive with a tiny weight rather than a zero prior.
        priors[c] = (priors[c] / n as f64).max(1e-12);
    }
    let s: f64 = priors.iter().sum();
    priors.iter_mut().for_each(|p| *p /= s);
    Gmm {
        dim: d,
        priors,
        means,
        covs,
    }
}

/// Fits K components to the rows of `data` (stride `dim`): k-means++ then EM.
pub fn fit<R: Rng>(
    data: &[f64],
    dim: usize,
    k: usize,
    opts: &EmOptions,
    rng: &mut R,
) -> Result<GmmFit, BehaviorError> {
    let n = data.len() / dim;
    check_supported(k, dim, n)?;
    let assign = kmeans(data, dim, k, 30, rng);
    fit_from_partition(data, dim, k, &assign, opts)
}

/// EM started from a given hard partition of the rows (`assign[i]` in 0..k), e.g. the
/// time-based one of [`time_partition`]; no randomness. Fails when the partition does not
/// match the data or leaves a cluster empty (EM could not start that component).
pub fn fit_from_partition(
    data: &[f64],
    dim: usize,
    k: usize,
    assign: &[usize],
    opts: &EmOptions,
) -> Result<GmmFit, BehaviorError> {
    let n = data.len() / dim;
    check_supported(k, dim, n)?;
    let mut counts = vec![0usize; k];
    for &a in assign {
        if a >= k {
            return Err(BehaviorError::Learning {
                reason: format!("initial partition names cluster {a} of {k}"),
            });
        }
        counts[a] += 1;
    }
    if assign.len() != n || counts.contains(&0) {
        return Err(BehaviorError::Learning {
            reason: format!(
                "initial partition of {} rows into {k} clusters does not cover {n} rows or leaves a cluster empty",
                assign.len()
            ),
        });
    }
    let mut resp = vec![0.0; n * k];
    for (i, &a) in assign.iter().enumerate() {
        resp[i * k + a] = 1.0;
    }
    let mut gmm = m_step(data, &resp, k, dim, opts.regularization);
    let mut ll_prev = f64::NEG_INFINITY;
    let mut iterations = 0;
    let mut ll = e_step(&gmm, data, &mut resp)?;
    while iterations < opts.max_iterations {
        iterations += 1;
        gmm = m_step(data, &resp, k, dim, opts.regularization);
        ll = e_step(&gmm, data, &mut resp)?;
        if !ll.is_finite() {
            return Err(BehaviorError::Learning {
                reason: format!("EM log-likelihood became {ll} with K = {k}"),
            });
        }
        if (ll - ll_prev) / (n as f64) < opts.tolerance {
            break;
        }
        ll_prev = ll;
    }
    Ok(GmmFit {
        gmm,
        log_likelihood: ll,
        iterations,
    })
}

/// SEDS's time-based initialisation (the toolbox's `init_GMM_timeBased`): sample j of a
/// demonstration of m samples goes to cluster ⌊k·j/m⌋, so that every component starts on
/// one phase of the motion, shared by all demonstrations. Unlike k-means++ it involves no
/// random draw, so the learned model does not depend on the seed. `lengths` are the
/// demonstrations' sample counts in the order their rows appear in the data.
pub fn time_partition(lengths: &[usize], k: usize) -> Vec<usize> {
    let k = k.max(1);
    lengths
        .iter()
        .flat_map(|&m| (0..m).map(move |j| (j * k / m.max(1)).min(k - 1)))
        .collect()
}

/// The best of `inits` runs of [`fit`] (k-means++ from successive states of `rng`, then EM),
/// by log-likelihood — scikit-learn's `n_init`. One k-means++ draw can leave EM in a poor
/// local optimum, which then decides both the BIC choice of K and SEDS's starting point;
/// keeping the best of several makes the learned model depend much less on the seed. EM is
/// cheap next to the SEDS optimisation. `inits` = 0 is treated as 1; with 1 this is exactly
/// [`fit`] (same result, same use of `rng`).
pub fn fit_best<R: Rng>(
    data: &[f64],
    dim: usize,
    k: usize,
    opts: &EmOptions,
    inits: usize,
    rng: &mut R,
) -> Result<GmmFit, BehaviorError> {
    let mut best = fit(data, dim, k, opts, rng)?;
    for _ in 1..inits.max(1) {
        // A run that fails numerically is skipped: the first run already gave a valid fit.
        if let Ok(f) = fit(data, dim, k, opts, rng) {
            if f.log_likelihood > best.log_likelihood {
                best = f;
            }
        }
    }
    Ok(best)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn recovers_two_gaussians_and_bic_prefers_two() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let noise = Normal::new(0.0, 0.3).unwrap();
        let mut data = Vec::new();
        for i in 0..400 {
            let c = if i % 4 == 0 { 5.0 } else { -5.0 };
            data.push(c + noise.sample(&mut rng));
            data.push(-c + noise.sample(&mut rng));
        }
        let opts = EmOptions::default();
        let bics: Vec<f64> = (1..=4)
            .map(|k| {
                let f = fit(&data, 2, k, &opts, &mut rng).unwrap();
                bic(f.log_likelihood, k, 2, 400)
            })
            .collect();
        let best = bics
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(best + 1, 2, "{bics:?}");
        let f = fit(&data, 2, 2, &opts, &mut rng).unwrap();
        let mut p = f.gmm.priors.clone();
        p.sort_by(f64::total_cmp);
        assert!(
            (p[0] - 0.25).abs() < 0.02 && (p[1] - 0.75).abs() < 0.02,
            "{p:?}"
        );
    }

    #[test]
    fn em_runs_in_every_dimension_up_to_its_limit_and_refuses_more_with_an_error() {
        // 5 takes the steps' general path (2, 3, 4 and 6 are unrolled), 9 is past the limit.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 1.0).unwrap();
        for d in [2, 3, 4, 5, 6, MAX_EM_DIM] {
            let data: Vec<f64> = (0..200 * d)
                .map(|i| noise.sample(&mut rng) + if i / d < 100 { 0.0 } else { 8.0 })
                .collect();
            let fit = fit(&data, d, 2, &EmOptions::default(), &mut rng).unwrap();
            let mut halves: Vec<f64> = fit.gmm.priors.clone();
            halves.sort_by(f64::total_cmp);
            assert!((halves[0] - 0.5).abs() < 0.05, "d {d}: priors {halves:?}");
        }
        let d = MAX_EM_DIM + 1;
        let data: Vec<f64> = (0..200 * d).map(|_| noise.sample(&mut rng)).collect();
        match fit(&data, d, 2, &EmOptions::default(), &mut rng) {
            Err(BehaviorError::Learning { reason }) => assert!(reason.contains("dimensions")),
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    #[test]
    fn too_many_components_is_an_error() {
        let data = vec![0.0; 2 * 10];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        assert!(matches!(
            fit(&data, 2, 8, &EmOptions::default(), &mut rng),
            Err(BehaviorError::TooManyComponents { .. })
        ));
    }

    #[test]
    fn best_of_several_inits_is_never_worse_and_one_init_is_plain_fit() {
        // Three well separated blobs of unequal size: a single k-means++ draw sometimes
        // puts two centres in one blob; the best of several runs must not lose to any run.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let noise = Normal::new(0.0, 0.4).unwrap();
        let mut data = Vec::new();
        for i in 0..300 {
            let (cx, cy) = match i % 6 {
                0 => (6.0, 0.0),
                1 | 2 => (0.0, 6.0),
                _ => (-6.0, -6.0),
            };
            data.push(cx + noise.sample(&mut rng));
            data.push(cy + noise.sample(&mut rng));
        }
        let opts = EmOptions::default();
        for seed in 0..5 {
            let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let mut b = a.clone();
            let singles: Vec<f64> = (0..4)
                .map(|_| fit(&data, 2, 3, &opts, &mut a).unwrap().log_likelihood)
                .collect();
            let best = fit_best(&data, 2, 3, &opts, 4, &mut b).unwrap();
            let max = singles.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(best.log_likelihood, max, "seed {seed}: {singles:?}");
            let mut c = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let one = fit_best(&data, 2, 3, &opts, 1, &mut c).unwrap();
            assert_eq!(one.log_likelihood, singles[0]);
            assert_eq!(
                one.gmm,
                fit(
                    &data,
                    2,
                    3,
                    &opts,
                    &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed)
                )
                .unwrap()
                .gmm
            );
        }
    }

    #[test]
    fn time_partition_splits_each_demo_into_phases_and_em_starts_from_it() {
        let p = time_partition(&[4, 6], 2);
        assert_eq!(p, vec![0, 0, 1, 1, 0, 0, 0, 1, 1, 1]);
        // Two demos moving along a line: phases are separated in space, EM keeps them.
        let mut data = Vec::new();
        for d in 0..2 {
            for j in 0..50 {
                let t = j as f64 / 50.0 + 0.001 * d as f64;
                data.extend_from_slice(&[t, (t * 3.0).sin()]);
            }
        }
        let assign = time_partition(&[50, 50], 3);
        let f = fit_from_partition(&data, 2, 3, &assign, &EmOptions::default()).unwrap();
        assert!(f.log_likelihood.is_finite());
        let mut m: Vec<f64> = f.gmm.means.iter().map(|m| m[0]).collect();
        m.sort_by(f64::total_cmp);
        assert!(
            m[0] < 0.34 && m[1] > 0.3 && m[1] < 0.7 && m[2] > 0.66,
            "{m:?}"
        );
        // A partition that leaves a cluster empty, or has the wrong length, is refused.
        assert!(fit_from_partition(&data, 2, 4, &assign, &EmOptions::default()).is_err());
        assert!(fit_from_partition(&data, 2, 3, &assign[1..], &EmOptions::default()).is_err());
    }
}
