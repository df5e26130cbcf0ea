//! The evaluation's figures: accuracy from the first full window on, lag after each change
//! of goal, and the time per step.

use serde::Serialize;

/// A prediction "follows" a new goal once it has equalled it for this many consecutive steps
/// (or up to the end of the trajectory or the next change, when fewer remain).
pub const FOLLOW_STEPS: usize = 5;

/// Steps from each change of goal until the prediction equals the new goal and stays so for
/// [`FOLLOW_STEPS`] steps; `None` when it never does before the next change or the end.
/// `predicted[i]` is the predicted goal at sample i (`None` for no prediction or a tie).
pub fn lags(labels: &[usize], predicted: &[Option<usize>], hold: usize) -> Vec<Option<usize>> {
    let n = labels.len().min(predicted.len());
    lags_of_runs(&runs(&labels[..n]), &runs(&predicted[..n]), n, hold)
}

/// A per-step sequence in run-length form: `(first step, value)` of each maximal run.
pub fn runs<T: PartialEq + Copy>(steps: &[T]) -> Vec<(usize, T)> {
    let mut out: Vec<(usize, T)> = Vec::new();
    for (i, &v) in steps.iter().enumerate() {
        if out.last().is_none_or(|&(_, last)| last != v) {
            out.push((i, v));
        }
    }
    out
}

/// [`lags`] on run-length sequences over steps `0..len` (`labels` from step 0 on, each run's
/// value differing from the one before; `predicted` likewise, or starting later where
/// nothing was predicted before), for each change of label (each run after the first). The
/// one definition of "the prediction followed": the offline evaluation and the study use it
/// per sample, `run`'s report on the goal segments its services record.
pub fn lags_of_runs<T: PartialEq + Copy>(
    labels: &[(usize, T)],
    predicted: &[(usize, Option<T>)],
    len: usize,
    hold: usize,
) -> Vec<Option<usize>> {
    let hold = hold.max(1);
    let run_end = |runs: &[(usize, Option<T>)], k: usize| runs.get(k + 1).map_or(len, |r| r.0);
    (1..labels.len())
        .map(|k| {
            let (change, goal) = labels[k];
            let end = labels.get(k + 1).map_or(len, |r| r.0).min(len);
            // Runs are maximal, so a hold starts at a predicted run's start (or at the change).
            (0..predicted.len())
                .filter(|&j| predicted[j].1 == Some(goal))
                .find_map(|j| {
                    let start = predicted[j].0.max(change);
                    let stop = run_end(predicted, j).min(end);
                    (start < stop && stop >= (start + hold).min(end)).then(|| start - change)
                })
        })
        .collect()
}

/// Steps available after each change of goal: to the next change or the end.
pub fn windows_after_changes(labels: &[usize]) -> Vec<usize> {
    let n = labels.len();
    let changes: Vec<usize> = (1..n).filter(|&i| labels[i] != labels[i - 1]).collect();
    changes
        .iter()
        .enumerate()
        .map(|(k, &c)| changes.get(k + 1).copied().unwrap_or(n) - c)
        .collect()
}

/// Mean, median and max of the lags that were followed, and how many never were.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct LagStats {
    pub changes: usize,
    pub mean: Option<f64>,
    pub median: Option<f64>,
    pub max: Option<usize>,
    pub never: usize,
    /// Mean over all changes with a never-followed change counted as the steps that
    /// remained after it (a lower bound on its lag): comparable across methods that miss
    /// different numbers of changes, unlike `mean`.
    pub mean_censored: Option<f64>,
}

impl LagStats {
    /// `available[i]`: the steps after change i (see [`windows_after_changes`]); may be
    /// empty, in which case `mean_censored` is `None`.
    pub fn from_lags_censored(lags: &[Option<usize>], available: &[usize]) -> Self {
        let mut s = Self::from_lags(lags);
        if available.len() == lags.len() && !lags.is_empty() {
            let total: usize = lags
                .iter()
                .zip(available)
                .map(|(l, a)| l.unwrap_or(*a))
                .sum();
            s.mean_censored = Some(total as f64 / lags.len() as f64);
        }
        s
    }

    pub fn from_lags(lags: &[Option<usize>]) -> Self {
        let mut got: Vec<usize> = lags.iter().flatten().copied().collect();
        got.sort_unstable();
        let never = lags.len() - got.len();
        let mean = (!got.is_empty()).then(|| got.iter().sum::<usize>() as f64 / got.len() as f64);
        let median = (!got.is_empty()).then(|| {
            let m = got.len() / 2;
            if got.len() % 2 == 1 {
                got[m] as f64
            } else {
                (got[m - 1] + got[m]) as f64 / 2.0
            }
        });
        Self {
            changes: lags.len(),
            mean,
            median,
            max: got.last().copied(),
            never,
            mean_censored: None,
        }
    }
}

/// Time per predictor step, microseconds.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StepStats {
    pub mean: f64,
    pub p99: f64,
    pub steps: u64,
}

/// Collects step times (nanoseconds) into a histogram.
pub struct StepTimer {
    hist: hdrhistogram::Histogram<u64>,
}

impl Default for StepTimer {
    fn default() -> Self {
        Self::new()
    }
}

impl StepTimer {
    pub fn new() -> Self {
        // 1 ns .. 60 s at 3 significant digits; these bounds are valid, so this cannot fail.
        let hist = hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3)
            .unwrap_or_else(|_| hdrhistogram::Histogram::new(3).unwrap_or_else(|_| unreachable!()));
        Self { hist }
    }

    pub fn record(&mut self, nanos: u64) {
        self.hist.saturating_record(nanos.max(1));
    }

    pub fn stats(&self) -> StepStats {
        StepStats {
            mean: self.hist.mean() / 1000.0,
            p99: self.hist.value_at_quantile(0.99) as f64 / 1000.0,
            steps: self.hist.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lag_counts_steps_until_held() {
        let labels = [0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 1];
        let p = |v: &[usize]| v.iter().map(|&x| Some(x)).collect::<Vec<_>>();
        // Switches at sample 6 and holds: lag 3.
        let pred = p(&[0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1]);
        assert_eq!(lags(&labels, &pred, 5), vec![Some(3)]);
        // A brief flicker to 1 at sample 4 does not count.
        let pred = p(&[0, 0, 0, 0, 1, 0, 0, 1, 1, 1, 1, 1]);
        assert_eq!(lags(&labels, &pred, 5), vec![Some(4)]);
        // Held to the end with fewer than 5 samples left still follows.
        let pred = p(&[0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1]);
        assert_eq!(lags(&labels, &pred, 5), vec![Some(6)]);
        let pred = p(&[0; 12]);
        assert_eq!(lags(&labels, &pred, 5), vec![None]);
        let s = LagStats::from_lags(&[Some(3), None, Some(5), Some(10)]);
        assert_eq!((s.changes, s.never, s.max), (4, 1, Some(10)));
        assert_eq!(s.median, Some(5.0));
        assert!((s.mean.unwrap_or_default() - 6.0).abs() < 1e-12);
        assert_eq!(windows_after_changes(&[0, 0, 1, 1, 1, 0, 0]), vec![3, 2]);
        let c = LagStats::from_lags_censored(&[Some(1), None], &[3, 2]);
        assert_eq!(c.mean_censored, Some(1.5));
    }

    #[test]
    fn the_run_length_lags_are_the_per_sample_definition() {
        use rand::{Rng, SeedableRng};
        // The definition, step by step: the first step from which the prediction holds the
        // new goal for `hold` steps (or to the next change).
        fn by_steps(
            labels: &[usize],
            predicted: &[Option<usize>],
            hold: usize,
        ) -> Vec<Option<usize>> {
            let n = labels.len();
            let changes: Vec<usize> = (1..n).filter(|&i| labels[i] != labels[i - 1]).collect();
            let mut out = Vec::new();
            for (ci, &c) in changes.iter().enumerate() {
                let end = changes.get(ci + 1).copied().unwrap_or(n);
                let hit = (c..end).find(|&s| {
                    let until = (s + hold.max(1)).min(end);
                    (s..until).all(|j| predicted[j] == Some(labels[c]))
                });
                out.push(hit.map(|s| s - c));
            }
            out
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..2000 {
            let n = rng.gen_range(1..40);
            let labels: Vec<usize> = (0..n).map(|_| rng.gen_range(0..3)).collect();
            let predicted: Vec<Option<usize>> = (0..n)
                .map(|_| rng.gen_bool(0.8).then(|| rng.gen_range(0..3)))
                .collect();
            let hold = rng.gen_range(0..6);
            assert_eq!(
                lags(&labels, &predicted, hold),
                by_steps(&labels, &predicted, hold),
                "{labels:?} {predicted:?} hold {hold}"
            );
        }
    }

    #[test]
    fn timer_reports_microseconds() {
        let mut t = StepTimer::new();
        for _ in 0..100 {
            t.record(2000);
        }
        let s = t.stats();
        assert!((s.mean - 2.0).abs() < 0.01);
        assert_eq!(s.steps, 100);
    }
}
