//! k-means with k-means++ seeding (Arthur & Vassilvitskii 2007): the initial partition for EM,
//! as SEDS initialises its GMM.

// Index loops mirror the matrix formulas they implement.
#![allow(clippy::needless_range_loop)]

use rand::Rng;

/// Rows of `data` (stride `dim`) grouped into `k` clusters; returns each row's cluster.
/// Deterministic for a given `rng` state. Needs `k ≤ rows`.
pub fn kmeans<R: Rng>(
    data: &[f64],
    dim: usize,
    k: usize,
    iterations: usize,
    rng: &mut R,
) -> Vec<usize> {
    let n = data.len() / dim;
    let row = |i: usize| &data[i * dim..(i + 1) * dim];
    let dist2 = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>();
    let mut centres: Vec<f64> = Vec::with_capacity(k * dim);
    centres.extend_from_slice(row(rng.gen_range(0..n)));
    let mut best: Vec<f64> = (0..n).map(|i| dist2(row(i), &centres[0..dim])).collect();
    for c in 1..k {
        let total: f64 = best.iter().sum();
        let pick = if total > 0.0 {
            let mut target = rng.gen::<f64>() * total;
            let mut chosen = n - 1;
            for (i, d) in best.iter().enumerate() {
                if target < *d {
                    chosen = i;
                    break;
                }
                target -= d;
            }
            chosen
        } else {
            rng.gen_range(0..n)
        };
        centres.extend_from_slice(row(pick));
        let new = &centres[c * dim..(c + 1) * dim];
        for (i, b) in best.iter_mut().enumerate() {
            *b = b.min(dist2(row(i), new));
        }
    }
    let mut assign = vec![0usize; n];
    for _ in 0..iterations.max(1) {
        let mut changed = false;
        for (i, a) in assign.iter_mut().enumerate() {
            let mut arg = 0;
            let mut min = f64::INFINITY;
            for c in 0..k {
                let d = dist2(row(i), &centres[c * dim..(c + 1) * dim]);
                if d < min {
                    min = d;
                    arg = c;
                }
            }
            if *a != arg {
                *a = arg;
                changed = true;
            }
        }
        let mut sums = vec![0.0; k * dim];
        let mut counts = vec![0usize; k];
        for (i, &a) in assign.iter().enumerate() {
            counts[a] += 1;
            for j in 0..dim {
                sums[a * dim + j] += data[i * dim + j];
            }
        }
        for c in 0..k {
            if counts[c] > 0 {
                for j in 0..dim {
                    centres[c * dim + j] = sums[c * dim + j] / counts[c] as f64;
                }
            }
        }
        if !changed {
            break;
        }
    }
    assign
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn separates_two_blobs() {
        let mut data = Vec::new();
        for i in 0..20 {
            let e = (i as f64) * 0.01;
            data.extend_from_slice(&[e, -e]);
            data.extend_from_slice(&[10.0 + e, 10.0 - e]);
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let a = kmeans(&data, 2, 2, 50, &mut rng);
        for i in 0..20 {
            assert_eq!(a[2 * i], a[0]);
            assert_eq!(a[2 * i + 1], a[1]);
        }
        assert_ne!(a[0], a[1]);
    }
}
