//! Dynamic time warping distance between two paths: the sum of Euclidean distances along the
//! optimal warping path (not normalised), as the LASA/SEDS figures define DTWD and as SPD
//! (paper eq. 7) compares paths.

use glam::DVec3;

/// Reusable DP rows so that repeated distances (SPD, every step, every goal) allocate nothing
/// once the scratch has grown to the longest path seen.
#[derive(Debug, Clone, Default)]
pub struct DtwScratch {
    prev: Vec<f64>,
    curr: Vec<f64>,
}

impl DtwScratch {
    /// Scratch that needs no growth for paths whose second argument has up to `len` points.
    pub fn with_capacity(len: usize) -> Self {
        Self {
            prev: Vec::with_capacity(len),
            curr: Vec::with_capacity(len),
        }
    }
}

/// DTW distance between `a` and `b`; zero when both are empty, infinite when only one is.
pub fn dtw_distance(a: &[DVec3], b: &[DVec3], scratch: &mut DtwScratch) -> f64 {
    if a.is_empty() || b.is_empty() {
        return if a.len() == b.len() {
            0.0
        } else {
            f64::INFINITY
        };
    }
    let m = b.len();
    let DtwScratch { prev, curr } = scratch;
    prev.clear();
    prev.resize(m, f64::INFINITY);
    curr.clear();
    curr.resize(m, f64::INFINITY);
    // First row: a[0] against the prefix of b.
    let mut acc = 0.0;
    for (j, bj) in b.iter().enumerate() {
        acc += a[0].distance(*bj);
        prev[j] = acc;
    }
    for ai in &a[1..] {
        curr[0] = prev[0] + ai.distance(b[0]);
        for j in 1..m {
            let best = prev[j].min(prev[j - 1]).min(curr[j - 1]);
            curr[j] = best + ai.distance(b[j]);
        }
        std::mem::swap(prev, curr);
    }
    prev[m - 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, step: f64, offset: f64) -> Vec<DVec3> {
        (0..n)
            .map(|i| DVec3::new(i as f64 * step, offset, 0.0))
            .collect()
    }

    #[test]
    fn identical_paths_are_zero() {
        let a = line(10, 1.0, 0.0);
        assert_eq!(dtw_distance(&a, &a, &mut DtwScratch::default()), 0.0);
    }

    #[test]
    fn resampled_path_is_cheap_and_offset_path_is_not() {
        let a = line(10, 1.0, 0.0);
        let dense = line(19, 0.5, 0.0);
        let shifted = line(10, 1.0, 2.0);
        let mut s = DtwScratch::default();
        let d_dense = dtw_distance(&a, &dense, &mut s);
        let d_shift = dtw_distance(&a, &shifted, &mut s);
        // Every point of the dense path is within 0.5 of a point of `a`.
        assert!(d_dense <= 0.5 * 19.0, "{d_dense}");
        // Each of the ≥10 warping steps costs at least the offset 2.
        assert!(d_shift >= 20.0 - 1e-12, "{d_shift}");
        assert!(d_dense < d_shift);
    }

    #[test]
    fn symmetric_and_handles_empty() {
        let a = line(5, 1.0, 0.0);
        let b: Vec<DVec3> = (0..7)
            .map(|i| DVec3::new(i as f64 * 0.7, (i as f64).sin(), 0.0))
            .collect();
        let mut s = DtwScratch::default();
        let ab = dtw_distance(&a, &b, &mut s);
        let ba = dtw_distance(&b, &a, &mut s);
        assert!((ab - ba).abs() < 1e-12);
        assert_eq!(dtw_distance(&[], &[], &mut s), 0.0);
        assert!(dtw_distance(&a, &[], &mut s).is_infinite());
    }
}
