//! Limited-memory BFGS with a strong-Wolfe line search (Nocedal & Wright, Numerical
//! Optimization, alg. 7.4 and 3.5-3.6), the quasi-Newton solver SEDS learning runs on.
//!
//! Hand-written rather than taken from a crate because it is the inner loop of learning: it
//! works on plain `Vec<f64>`, reports progress per iteration, treats a non-finite cost as
//! "step too long" (an exploding covariance must not end the search) and allocates only
//! at the start.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

/// When to stop.
#[derive(Debug, Clone, Copy)]
pub struct LbfgsOptions {
    pub max_iterations: usize,
    /// Number of correction pairs kept.
    pub memory: usize,
    /// Stop when the largest gradient component falls below this.
    pub gradient_tolerance: f64,
    /// Stop when an iteration lowers the cost by less than this fraction of it.
    pub relative_tolerance: f64,
}

impl Default for LbfgsOptions {
    fn default() -> Self {
        Self {
            max_iterations: 500,
            memory: 10,
            gradient_tolerance: 1e-9,
            relative_tolerance: 1e-10,
        }
    }
}

/// Why the optimiser stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopReason {
    Gradient,
    Progress,
    Iterations,
    LineSearch,
}

/// The minimiser found and how.
#[derive(Debug, Clone)]
pub struct LbfgsResult {
    pub x: Vec<f64>,
    pub cost: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub stop: StopReason,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Minimises `f`, which returns the cost at `x` and writes its gradient into the second
/// argument. `progress(iteration, cost)` is called after every iteration.
pub fn minimize(
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    x0: Vec<f64>,
    opts: &LbfgsOptions,
    progress: &mut dyn FnMut(usize, f64),
) -> LbfgsResult {
    let n = x0.len();
    let mut x = x0;
    let mut g = vec![0.0; n];
    let mut fx = f(&x, &mut g);
    let mut evaluations = 1;
    let m = opts.memory.max(1);
    let mut s_hist: Vec<Vec<f64>> = Vec::with_capacity(m);
    let mut y_hist: Vec<Vec<f64>> = Vec::with_capacity(m);
    let mut rho: Vec<f64> = Vec::with_capacity(m);
    let mut alpha_buf = vec![0.0; m];
    let mut d = vec![0.0; n];
    let mut x_new = vec![0.0; n];
    let mut g_new = vec![0.0; n];
    let mut stop = StopReason::Iterations;
    let mut iterations = 0;
    if !fx.is_finite() {
        return LbfgsResult {
            x,
            cost: fx,
            iterations,
            evaluations,
            stop: StopReason::LineSearch,
        };
    }
    while iterations < opts.max_iterations {
        if g.iter().fold(0.0f64, |a, v| a.max(v.abs())) < opts.gradient_tolerance {
            stop = StopReason::Gradient;
            break;
        }
        // Two-loop recursion: d = −H g.
        d.copy_from_slice(&g);
        let h = s_hist.len();
        for i in (0..h).rev() {
            alpha_buf[i] = rho[i] * dot(&s_hist[i], &d);
            for (dj, yj) in d.iter_mut().zip(&y_hist[i]) {
                *dj -= alpha_buf[i] * yj;
            }
        }
        let gamma = if h > 0 {
            dot(&s_hist[h - 1], &y_hist[h - 1]) / dot(&y_hist[h - 1], &y_hist[h - 1])
        } else {
            1.0 / g.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300)
        };
        d.iter_mut().for_each(|v| *v *= gamma);
        for i in 0..h {
            let beta = rho[i] * dot(&y_hist[i], &d);
            for (dj, sj) in d.iter_mut().zip(&s_hist[i]) {
                *dj += (alpha_buf[i] - beta) * sj;
            }
        }
        d.iter_mut().for_each(|v| *v = -*v);
        let mut dg = dot(&d, &g);
        if dg >= 0.0 {
            // Not a descent direction (curvature info went stale): restart from steepest descent.
            s_hist.clear();
            y_hist.clear();
            rho.clear();
            let scale = 1.0 / g.iter().map(|v| v * v).sum::<f64>().sqrt().max(1e-300);
            for (dj, gj) in d.iter_mut().zip(&g) {
                *dj = -gj * scale;
            }
            dg = dot(&d, &g);
        }
        let Some((step, f_new, evals)) = line_search(f, &x, fx, &g, &d, dg, &mut x_new, &mut g_new)
        else {
            stop = StopReason::LineSearch;
            break;
        };
        evaluations += evals;
        iterations += 1;
        // Correction pair.
        let mut s: Vec<f64> = if s_hist.len() == m {
            rho.remove(0);
            y_hist.remove(0);
            s_hist.remove(0)
        } else {
            vec![0.0; n]
        };
        let mut y = vec![0.0; n];
        for j in 0..n {
            s[j] = step * d[j];
            y[j] = g_new[j] - g[j];
        }
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&y, &y).max(1e-300) {
            rho.push(1.0 / sy);
            s_hist.push(s);
            y_hist.push(y);
        }
        let decrease = fx - f_new;
        std::mem::swap(&mut x, &mut x_new);
        std::mem::swap(&mut g, &mut g_new);
        fx = f_new;
        progress(iterations, fx);
        if decrease <= opts.relative_tolerance * fx.abs().max(1e-300) {
            stop = StopReason::Progress;
            break;
        }
    }
    LbfgsResult {
        x,
        cost: fx,
        iterations,
        evaluations,
        stop,
    }
}

/// Strong-Wolfe line search along `d`; on success `x_new`/`g_new` hold the accepted point.
#[allow(clippy::too_many_arguments)]
fn line_search(
    f: &mut dyn FnMut(&[f64], &mut [f64]) -> f64,
    x: &[f64],
    f0: f64,
    g0: &[f64],
    d: &[f64],
    dg0: f64,
    x_new: &mut [f64],
    g_new: &mut [f64],
) -> Option<(f64, f64, usize)> {
    const C1: f64 = 1e-4;
    const C2: f64 = 0.9;
    let _ = g0;
    let mut evals = 0;
    let mut eval = |a: f64, x_new: &mut [f64], g_new: &mut [f64]| -> (f64, f64) {
        for j in 0..x.len() {
            x_new[j] = x[j] + a * d[j];
        }
        let fa = f(x_new, g_new);
        let fa = if fa.is_finite() { fa } else { f64::INFINITY };
        (fa, dot(g_new, d))
    };
    let (mut a_prev, mut f_prev, mut dg_prev) = (0.0, f0, dg0);
    let mut a = 1.0;
    for i in 0..40 {
        let (fa, dga) = eval(a, x_new, g_new);
        evals += 1;
        if fa > f0 + C1 * a * dg0 || (i > 0 && fa >= f_prev) {
            return zoom(
                &mut eval, f0, dg0, a_prev, f_prev, dg_prev, a, fa, x_new, g_new, evals,
            );
        }
        if dga.abs() <= -C2 * dg0 {
            return Some((a, fa, evals));
        }
        if dga >= 0.0 {
            return zoom(
                &mut eval, f0, dg0, a, fa, dga, a_prev, f_prev, x_new, g_new, evals,
            );
        }
        a_prev = a;
        f_prev = fa;
        dg_prev = dga;
        a *= 2.0;
    }
    None
}

/// Evaluates the cost and directional derivative at a step, filling the trial point and gradient.
type LineEval<'a> = dyn FnMut(f64, &mut [f64], &mut [f64]) -> (f64, f64) + 'a;

#[allow(clippy::too_many_arguments)]
fn zoom(
    eval: &mut LineEval<'_>,
    f0: f64,
    dg0: f64,
    mut lo: f64,
    mut f_lo: f64,
    mut dg_lo: f64,
    mut hi: f64,
    mut f_hi: f64,
    x_new: &mut [f64],
    g_new: &mut [f64],
    mut evals: usize,
) -> Option<(f64, f64, usize)> {
    const C1: f64 = 1e-4;
    const C2: f64 = 0.9;
    let mut best: Option<(f64, f64)> = None;
    for _ in 0..40 {
        // Quadratic interpolation from (lo, f_lo, dg_lo) and (hi, f_hi), safeguarded.
        let width = hi - lo;
        let mut a = if f_hi.is_finite() {
            let denom = 2.0 * (f_hi - f_lo - dg_lo * width);
            if denom > 0.0 {
                lo - dg_lo * width * width / denom
            } else {
                lo + 0.5 * width
            }
        } else {
            lo + 0.1 * width
        };
        let (amin, amax) = (lo.min(hi), lo.max(hi));
        let margin = 0.1 * (amax - amin);
        if !(a > amin + margin && a < amax - margin) {
            a = 0.5 * (lo + hi);
        }
        let (fa, dga) = eval(a, x_new, g_new);
        evals += 1;
        if fa > f0 + C1 * a * dg0 || fa >= f_lo {
            hi = a;
            f_hi = fa;
        } else {
            if dga.abs() <= -C2 * dg0 {
                return Some((a, fa, evals));
            }
            best = Some((a, fa));
            if dga * (hi - lo) >= 0.0 {
                hi = lo;
                f_hi = f_lo;
            }
            lo = a;
            f_lo = fa;
            dg_lo = dga;
        }
        if (hi - lo).abs() < 1e-16 * lo.abs().max(1e-300) {
            break;
        }
    }
    // Accept the best sufficient-decrease point even without the curvature condition.
    let (a, _) = best.or(if lo > 0.0 { Some((lo, f_lo)) } else { None })?;
    let (fa, _) = eval(a, x_new, g_new);
    evals += 1;
    (fa < f0).then_some((a, fa, evals))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_rosenbrock() {
        let mut f = |x: &[f64], g: &mut [f64]| {
            let (a, b) = (x[0], x[1]);
            g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
            g[1] = 200.0 * (b - a * a);
            (1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2)
        };
        let opts = LbfgsOptions {
            max_iterations: 200,
            ..LbfgsOptions::default()
        };
        let r = minimize(&mut f, vec![-1.2, 1.0], &opts, &mut |_, _| {});
        assert!(r.cost < 1e-10, "{r:?}");
        assert!((r.x[0] - 1.0).abs() < 1e-5 && (r.x[1] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn survives_non_finite_regions() {
        // exp blows up for large x; the search must back off instead of stopping.
        let mut f = |x: &[f64], g: &mut [f64]| {
            g[0] = (x[0]).exp() - 1.0;
            (x[0]).exp() - x[0]
        };
        let r = minimize(
            &mut f,
            vec![-800.0],
            &LbfgsOptions::default(),
            &mut |_, _| {},
        );
        assert!(r.x[0].abs() < 1e-4, "{r:?}");
    }
}
