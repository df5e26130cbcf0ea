//! The DTW distance of `behavior::dtw` (sum of Euclidean distances along the optimal warping
//! path), restructured for SPD's hot loop: each row's point distances are computed first in
//! a loop without dependencies (which the compiler vectorises), then the DP recurrence runs
//! over plain slices without bounds checks. Same result, about twice as fast.

use glam::DVec3;

/// Reusable rows; grown once to the longest second path, then never reallocated.
#[derive(Debug, Clone, Default)]
pub(crate) struct DtwRows {
    prev: Vec<f64>,
    curr: Vec<f64>,
    dist: Vec<f64>,
}

impl DtwRows {
    pub(crate) fn with_capacity(len: usize) -> Self {
        Self {
            prev: Vec::with_capacity(len),
            curr: Vec::with_capacity(len),
            dist: Vec::with_capacity(len),
        }
    }
}

#[inline]
fn min(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// DTW distance between `a` and `b`; 0 when both are empty, ∞ when one is. A NaN point
/// makes the result NaN (the posterior treats it as +∞).
pub(crate) fn dtw(a: &[DVec3], b: &[DVec3], rows: &mut DtwRows) -> f64 {
    if a.is_empty() || b.is_empty() {
        return if a.len() == b.len() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let m = b.len();
    let DtwRows { prev, curr, dist } = rows;
    prev.resize(m, 0.0);
    curr.resize(m, 0.0);
    dist.resize(m, 0.0);
    let mut acc = 0.0;
    for (p, bj) in prev.iter_mut().zip(b) {
        acc += a[0].distance(*bj);
        *p = acc;
    }
    let mut poisoned = !acc.is_finite();
    for ai in &a[1..] {
        for (d, bj) in dist.iter_mut().zip(b) {
            *d = ai.distance(*bj);
        }
        let mut left = prev[0] + dist[0];
        curr[0] = left;
        for ((c, d), w) in curr[1..].iter_mut().zip(&dist[1..]).zip(prev.windows(2)) {
            left = min(min(w[0], w[1]), left) + d;
            *c = left;
        }
        poisoned |= left.is_nan();
        std::mem::swap(prev, curr);
    }
    if poisoned {
        f64::NAN
    } else {
        prev[m - 1]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{dtw_distance, DtwScratch};

    #[test]
    fn equals_the_reference_dtw() {
        let path = |n: usize, f: f64| -> Vec<DVec3> {
            (0..n)
                .map(|i| {
                    let t = i as f64 * f;
                    DVec3::new(t, (3.0 * t).sin(), 0.2 * t * t)
                })
                .collect()
        };
        let mut rows = DtwRows::default();
        let mut s = DtwScratch::default();
        for (n, m) in [(1, 1), (1, 7), (9, 1), (20, 40), (40, 40), (33, 17)] {
            let a = path(n, 0.07);
            let b = path(m, 0.05);
            let fast = dtw(&a, &b, &mut rows);
            let slow = dtw_distance(&a, &b, &mut s);
            assert!(
                (fast - slow).abs() <= 1e-12 * slow.max(1.0),
                "{n}x{m}: {fast} vs {slow}"
            );
        }
        assert_eq!(dtw(&[], &[], &mut rows), 0.0);
        assert!(dtw(&path(3, 0.1), &[], &mut rows).is_infinite());
        let mut bad = path(5, 0.1);
        bad[2] = DVec3::splat(f64::NAN);
        assert!(dtw(&bad, &path(5, 0.1), &mut rows).is_nan());
    }
}
