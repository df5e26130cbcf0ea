//! Tracks which observations of the window a predictor has already processed, so per-sample
//! work (SDD's deviation terms, SPD's rollouts) is done once per observation, not once per
//! step, as the window slides.
//!
//! The mirror keeps its own copy of the last observations it saw, in physical slots that the
//! predictor indexes its caches by. Each step it compares the window with its copy: the usual
//! case is "the previous window plus one new observation" and only that one needs work; any
//! other change (a reset, a cleared window, a jump) rebuilds every slot.

use std::ops::Range;

use super::{Observation, Window, MAX_GOALS};

/// What the predictor must recompute after [`Mirror::sync`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Sync {
    /// Nothing new since the last step.
    Unchanged,
    /// Only the newest observation is new.
    Appended,
    /// Every observation in view is new.
    Rebuilt,
}

impl Sync {
    /// The view indices whose cached terms must be recomputed, given the view after the
    /// sync: none, the newest, or all.
    pub(crate) fn stale(self, view: usize) -> Range<usize> {
        match self {
            Sync::Unchanged => view..view,
            Sync::Appended => view.saturating_sub(1)..view,
            Sync::Rebuilt => 0..view,
        }
    }
}

#[derive(Debug, Clone)]
pub(crate) struct Mirror {
    obs: Vec<Observation>,
    head: usize,
    len: usize,
    /// Number of observations in view after the last sync (the latest min(window, cap)).
    view: usize,
}

impl Mirror {
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            obs: vec![Observation::default(); capacity.max(1)],
            head: 0,
            len: 0,
            view: 0,
        }
    }

    pub(crate) fn capacity(&self) -> usize {
        self.obs.len()
    }

    pub(crate) fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.view = 0;
    }

    /// Observations in view: the latest `min(window.len(), capacity)`.
    pub(crate) fn view(&self) -> usize {
        self.view
    }

    /// The physical slot of view index `i` (0 = oldest in view).
    pub(crate) fn slot(&self, i: usize) -> usize {
        (self.head + self.len - self.view + i) % self.obs.len()
    }

    /// Per goal, the sum over the observations in view of a per-observation cache laid out
    /// as `terms[slot * MAX_GOALS + g]` (SDD's deviations, the likelihood's log terms).
    pub(crate) fn sum_in_view(&self, terms: &[f64], count: usize) -> [f64; MAX_GOALS] {
        let mut sums = [0.0; MAX_GOALS];
        for i in 0..self.view {
            let slot = self.slot(i);
            let row = &terms[slot * MAX_GOALS..slot * MAX_GOALS + count];
            for (c, t) in sums.iter_mut().zip(row) {
                *c += t;
            }
        }
        sums
    }

    /// The observation in view at index `i`.
    pub(crate) fn get(&self, i: usize) -> &Observation {
        &self.obs[self.slot(i)]
    }

    fn logical(&self, i: usize) -> &Observation {
        &self.obs[(self.head + i) % self.obs.len()]
    }

    fn push(&mut self, o: Observation) {
        let cap = self.obs.len();
        let idx = (self.head + self.len) % cap;
        self.obs[idx] = o;
        if self.len < cap {
            self.len += 1;
        } else {
            self.head = (self.head + 1) % cap;
        }
    }

    /// Brings the mirror in line with the latest observations of `window`. Never allocates.
    pub(crate) fn sync(&mut self, window: &Window) -> Sync {
        let w = window.len();
        let n = w.min(self.obs.len());
        let offset = w - n;
        let window_at = |i: usize| window.get(offset + i);
        // Unchanged: our last n equal the window's last n.
        if n > 0 && self.len >= n && self.view == n {
            let base = self.len - n;
            if (0..n).all(|i| window_at(i) == Some(self.logical(base + i))) {
                return Sync::Unchanged;
            }
        }
        // Appended: our last n − 1 equal the window's first n − 1 in view.
        if n > 0 && self.len >= n - 1 {
            let base = self.len - (n - 1);
            if (0..n - 1).all(|i| window_at(i) == Some(self.logical(base + i))) {
                if let Some(latest) = window.latest() {
                    self.push(*latest);
                    self.view = n;
                    return Sync::Appended;
                }
            }
        }
        self.clear();
        for i in 0..n {
            if let Some(o) = window_at(i) {
                self.push(*o);
            }
        }
        self.view = n;
        Sync::Rebuilt
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obs(seq: u64) -> Observation {
        Observation {
            seq,
            ..Default::default()
        }
    }

    #[test]
    fn slides_appends_and_rebuilds() {
        let mut w = Window::new(3);
        let mut m = Mirror::new(3);
        w.push(obs(0));
        assert_eq!(m.sync(&w), Sync::Appended);
        assert_eq!(m.sync(&w), Sync::Unchanged);
        for s in 1..6 {
            w.push(obs(s));
            assert_eq!(m.sync(&w), Sync::Appended);
            let seqs: Vec<u64> = (0..m.view()).map(|i| m.get(i).seq).collect();
            let expect: Vec<u64> = w.iter().map(|o| o.seq).collect();
            assert_eq!(seqs, expect);
        }
        w.clear();
        w.push(obs(9));
        // A single new observation is all there is to compute.
        assert_eq!(m.sync(&w), Sync::Appended);
        assert_eq!(m.view(), 1);
        assert_eq!(m.get(0).seq, 9);
        // A jump of two observations at once rebuilds.
        w.push(obs(10));
        w.push(obs(11));
        assert_eq!(m.sync(&w), Sync::Rebuilt);
        assert_eq!(m.get(2).seq, 11);
    }

    #[test]
    fn larger_window_than_capacity_keeps_latest() {
        let mut w = Window::new(5);
        let mut m = Mirror::new(2);
        for s in 0..5 {
            w.push(obs(s));
            m.sync(&w);
        }
        assert_eq!(m.view(), 2);
        assert_eq!((m.get(0).seq, m.get(1).seq), (3, 4));
    }
}
