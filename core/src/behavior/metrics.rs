//! Accuracy and stability figures of a model against demonstrations, with the definitions the
//! published LASA/SEDS figures use (see `../shared/datasets/lasa/README.md`):
//! velocity RMSE, direction error ė, DTW distance, plus the stability checks.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::demos::DemoSet;
use super::dtw::{dtw_distance, DtwScratch};
use super::gmr::Gmr;
use super::rollout::RolloutOptions;

/// Mean over samples of sqrt(mean over dimensions of (f̂(ξ_i) − ξ̇_i)²).
pub fn vrmse(gmr: &Gmr, demos: &DemoSet) -> f64 {
    let d = demos.dim as f64;
    mean_over_samples(demos, |x, v| {
        let e = gmr.velocity(x) - v;
        Some((e.length_squared() / d).sqrt())
    })
}

/// Mean over samples of |1 − f̂(ξ_i)·ξ̇_i / (|f̂(ξ_i)| |ξ̇_i|)|; samples where either velocity
/// is zero (the still target) have no direction and are left out.
pub fn edot(gmr: &Gmr, demos: &DemoSet) -> f64 {
    mean_over_samples(demos, |x, v| {
        let f = gmr.velocity(x);
        let den = f.length() * v.length();
        (den > 1e-12).then(|| (1.0 - f.dot(v) / den).abs())
    })
}

/// The smallest ė any model with A^k + A^kᵀ ≺ 0 (and b^k = 0) can reach on `demos`.
/// Such a model always has ξ·f̂(ξ) < 0 — it can never move away from the target — so at a
/// sample moving outwards (ξ·ξ̇ > 0) its best direction is ξ̇ with the outward part removed,
/// whose error is 1 − sqrt(1 − cos²(ξ, ξ̇)). The mean of that over the samples (0 where the
/// motion is not outward) shows how much of a shape's ė is owed to the SEDS constraint
/// rather than to the fit.
pub fn edot_lower_bound(demos: &DemoSet) -> f64 {
    mean_over_samples(demos, |x, v| {
        let den = x.length() * v.length();
        (den > 1e-12).then(|| {
            let c = x.dot(v) / den;
            if c > 0.0 {
                1.0 - (1.0 - c * c).max(0.0).sqrt()
            } else {
                0.0
            }
        })
    })
}

fn mean_over_samples(demos: &DemoSet, mut f: impl FnMut(DVec3, DVec3) -> Option<f64>) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for d in &demos.demos {
        for (x, v) in d.positions.iter().zip(&d.velocities) {
            if let Some(e) = f(*x, *v) {
                sum += e;
                n += 1;
            }
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// Mean over demonstrations of the DTW distance between the demonstration and the model's
/// rollout from its first point (Euler step = the demonstration's sample period, at most
/// twice as many steps as the demonstration has samples).
pub fn dtwd(gmr: &Gmr, demos: &DemoSet) -> f64 {
    let tol = 1e-3 * bounding_box(demos).map_or(1.0, |(lo, hi)| (hi - lo).length());
    let mut scratch = DtwScratch::default();
    let mut path = Vec::new();
    let mut sum = 0.0;
    for d in &demos.demos {
        let Some(&start) = d.positions.first() else {
            continue;
        };
        let opts = RolloutOptions {
            dt: d.mean_period(),
            tolerance: tol,
            max_steps: 2 * d.len(),
        };
        let target = d.positions.last().copied().unwrap_or(DVec3::ZERO);
        gmr.rollout_into(start, target, &[], &opts, &mut path);
        sum += dtw_distance(&d.positions, &path, &mut scratch);
    }
    sum / demos.demos.len().max(1) as f64
}

/// The axis-aligned bounding box of all positions.
pub fn bounding_box(demos: &DemoSet) -> Option<(DVec3, DVec3)> {
    let mut it = demos.demos.iter().flat_map(|d| d.positions.iter());
    let first = *it.next()?;
    Some(it.fold((first, first), |(lo, hi), p| (lo.min(*p), hi.max(*p))))
}

/// Outcome of the grid convergence check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GridCheck {
    pub starts: usize,
    pub converged: usize,
    pub fraction: f64,
    /// The tolerance a rollout had to reach, model units.
    pub tolerance: f64,
    /// Simulated time allowed per rollout, seconds.
    pub horizon: f64,
}

/// Rolls the model out from a 20×20 grid (6×6×6 in 3-D) spanning the demonstrations'
/// bounding box enlarged 1.5× about its centre and counts the rollouts that end within 1% of
/// the box diagonal of the target (the origin) within `horizon_factor` times the longest
/// demonstration's duration. A numerical witness of the stability the parameterisation
/// guarantees, and a check that convergence is not impractically slow.
pub fn converged_fraction(gmr: &Gmr, demos: &DemoSet, horizon_factor: f64) -> GridCheck {
    let (lo, hi) = bounding_box(demos).unwrap_or((DVec3::splat(-1.0), DVec3::splat(1.0)));
    let centre = 0.5 * (lo + hi);
    let half = 0.75 * (hi - lo);
    let (lo, hi) = (centre - half, centre + half);
    let tolerance = 0.01 * (demos_extent(demos)).max(1e-9);
    let dt = demos
        .demos
        .iter()
        .map(|d| d.mean_period())
        .filter(|p| *p > 0.0)
        .fold(f64::INFINITY, f64::min);
    let dt = if dt.is_finite() { dt } else { 0.01 };
    let duration = demos
        .demos
        .iter()
        .map(|d| d.times.last().copied().unwrap_or(0.0) - d.times.first().copied().unwrap_or(0.0))
        .fold(0.0, f64::max)
        .max(dt * 100.0);
    let horizon = horizon_factor * duration;
    let opts = RolloutOptions {
        dt,
        tolerance,
        max_steps: (horizon / dt).ceil() as usize,
    };
    let n = if demos.dim == 3 { 6 } else { 20 };
    let nz = if demos.dim == 3 { n } else { 1 };
    let lin = |i: usize, a: f64, b: f64| a + (b - a) * i as f64 / (n - 1) as f64;
    let (mut starts, mut converged) = (0, 0);
    for i in 0..n {
        for j in 0..n {
            for k in 0..nz {
                let z = if nz == 1 { 0.0 } else { lin(k, lo.z, hi.z) };
                let start = DVec3::new(lin(i, lo.x, hi.x), lin(j, lo.y, hi.y), z);
                starts += 1;
                if converges(gmr, start, &opts) {
                    converged += 1;
                }
            }
        }
    }
    GridCheck {
        starts,
        converged,
        fraction: converged as f64 / starts as f64,
        tolerance,
        horizon,
    }
}

fn demos_extent(demos: &DemoSet) -> f64 {
    bounding_box(demos).map_or(1.0, |(lo, hi)| (hi - lo).length())
}

/// Like a rollout but without storing the path.
fn converges(gmr: &Gmr, start: DVec3, opts: &RolloutOptions) -> bool {
    let mut x = start;
    let tol2 = opts.tolerance * opts.tolerance;
    for _ in 0..opts.max_steps {
        if x.length_squared() <= tol2 {
            return true;
        }
        x += gmr.velocity(x) * opts.dt;
        if !x.is_finite() {
            return false;
        }
    }
    x.length_squared() <= tol2
}

/// All figures `model-check` reports.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModelMetrics {
    pub vrmse: f64,
    pub edot: f64,
    pub dtwd: f64,
    pub max_sym_eig: f64,
    pub converged_fraction: f64,
}

/// Every figure for `demos` (prepared like the training data). The grid horizon is 20 times
/// the longest demonstration.
pub fn evaluate(gmr: &Gmr, max_sym_eig: f64, demos: &DemoSet) -> (ModelMetrics, GridCheck) {
    let grid = converged_fraction(gmr, demos, 20.0);
    (
        ModelMetrics {
            vrmse: vrmse(gmr, demos),
            edot: edot(gmr, demos),
            dtwd: dtwd(gmr, demos),
            max_sym_eig,
            converged_fraction: grid.fraction,
        },
        grid,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::demos::Demonstration;

    fn set(positions: Vec<DVec3>, velocities: Vec<DVec3>) -> DemoSet {
        DemoSet {
            dim: 2,
            demos: vec![Demonstration {
                index: 0,
                times: (0..positions.len()).map(|i| i as f64).collect(),
                positions,
                velocities,
            }],
            warnings: vec![],
        }
    }

    #[test]
    fn edot_floor_is_one_for_outward_and_zero_for_inward_motion() {
        let p = vec![DVec3::new(1.0, 0.0, 0.0), DVec3::new(2.0, 0.0, 0.0)];
        let out = set(p.clone(), vec![DVec3::X, DVec3::X]);
        assert!((edot_lower_bound(&out) - 1.0).abs() < 1e-12);
        let inward = set(p.clone(), vec![-DVec3::X, DVec3::new(-1.0, 1.0, 0.0)]);
        assert_eq!(edot_lower_bound(&inward), 0.0);
        // 45° outward: the best allowed direction is the tangential part, cos = 1/√2.
        let diag = set(p, vec![DVec3::new(1.0, 1.0, 0.0); 2]);
        assert!((edot_lower_bound(&diag) - (1.0 - 0.5f64.sqrt())).abs() < 1e-12);
    }
}
