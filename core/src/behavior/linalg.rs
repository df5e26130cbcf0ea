//! Small dense linear algebra on row-major slices (n ≤ 6) for the learning code, where the
//! matrices are tiny and many: plain loops beat general-purpose matrix types here.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

/// What [`factor`] does with a pivot that is not positive (the matrix is not SPD).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Pivot {
    /// Stop and report failure: the caller asked whether the matrix is SPD.
    Refuse,
    /// Use `f64::MIN_POSITIVE` and go on: the matrix is SPD by construction and a
    /// non-positive pivot can only be rounding, so the caller wants a factor regardless.
    Floor,
}

/// The one Cholesky factorisation of the crate: writes the lower factor L of the n×n
/// row-major `a` into `l` (A = L Lᵀ). Returns false when a pivot is not positive and
/// `pivot` is [`Pivot::Refuse`]. Works on caller-provided storage so that the SEDS inner
/// loop can factor fixed-size arrays without allocating (see
/// [`cholesky_floored_into`]); `l` must be zero above the diagonal on entry.
#[inline]
fn factor(a: &[f64], n: usize, l: &mut [f64], pivot: Pivot) -> bool {
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                match pivot {
                    Pivot::Refuse if s.is_nan() || s <= 0.0 || !s.is_finite() => return false,
                    Pivot::Refuse => l[i * n + i] = s.sqrt(),
                    Pivot::Floor => l[i * n + i] = s.max(f64::MIN_POSITIVE).sqrt(),
                }
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    true
}

/// Lower Cholesky factor L of a symmetric positive-definite `a` (n×n); `None` if not SPD.
pub fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; n * n];
    factor(a, n, &mut l, Pivot::Refuse).then_some(l)
}

/// Cholesky factor of a matrix that is SPD by construction, into `l` (zeroed n×n), with
/// non-positive pivots (rounding) floored at `f64::MIN_POSITIVE` instead of failing.
#[inline]
pub fn cholesky_floored_into(a: &[f64], n: usize, l: &mut [f64]) {
    factor(a, n, l, Pivot::Floor);
}

/// Inverse of a lower-triangular matrix (lower triangular again).
pub fn lower_inverse(l: &[f64], n: usize) -> Vec<f64> {
    let mut inv = vec![0.0; n * n];
    lower_inverse_into(l, n, &mut inv);
    inv
}

/// [`lower_inverse`] into caller-provided storage (zeroed n×n), for the allocation-free
/// SEDS inner loop.
#[inline]
pub fn lower_inverse_into(l: &[f64], n: usize, inv: &mut [f64]) {
    for j in 0..n {
        inv[j * n + j] = 1.0 / l[j * n + j];
        for i in j + 1..n {
            let mut s = 0.0;
            for k in j..i {
                s -= l[i * n + k] * inv[k * n + j];
            }
            inv[i * n + j] = s / l[i * n + i];
        }
    }
}

/// ln |A| from its Cholesky factor.
pub fn log_det_from_cholesky(l: &[f64], n: usize) -> f64 {
    (0..n).map(|i| 2.0 * l[i * n + i].ln()).sum()
}

/// `a · b` for n×n matrices.
#[cfg(test)]
pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            let aik = a[i * n + k];
            for j in 0..n {
                c[i * n + j] += aik * b[k * n + j];
            }
        }
    }
    c
}

/// `a · bᵀ` for n×n matrices.
pub fn matmul_t(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            c[i * n + j] = (0..n).map(|k| a[i * n + k] * b[j * n + k]).sum();
        }
    }
    c
}

/// Transpose of an n×n matrix.
pub fn transpose(a: &[f64], n: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            t[j * n + i] = a[i * n + j];
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_inverse_round_trip() {
        let a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let l = cholesky(&a, 3).unwrap();
        let back = matmul_t(&l, &l, 3);
        for (x, y) in a.iter().zip(&back) {
            assert!((x - y).abs() < 1e-12);
        }
        let li = lower_inverse(&l, 3);
        let id = matmul(&li, &l, 3);
        for i in 0..3 {
            for j in 0..3 {
                let e = if i == j { 1.0 } else { 0.0 };
                assert!((id[i * 3 + j] - e).abs() < 1e-12);
            }
        }
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn floored_factor_matches_the_checked_one_on_spd_input_and_never_fails() {
        let a = [4.0, 2.0, 0.6, 2.0, 5.0, 1.0, 0.6, 1.0, 3.0];
        let mut l = [0.0; 9];
        cholesky_floored_into(&a, 3, &mut l);
        assert_eq!(cholesky(&a, 3).unwrap(), l.to_vec());
        let mut l = [0.0; 4];
        cholesky_floored_into(&[1.0, 2.0, 2.0, 1.0], 2, &mut l);
        assert!(l.iter().all(|v| !v.is_nan()));
        assert_eq!(l[3], f64::MIN_POSITIVE.sqrt());
    }
}
