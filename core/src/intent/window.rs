//! The short-term window ζ_{U_{T−(N−1)} → U_T}: the latest N observations of the user's input.
//!
//! A plain fixed-capacity ring, allocated once. (The lock-free variant that lets predictors
//! run on their own thread lives in the services layer and copies into this one.)

use glam::DVec3;

use super::config::MAX_WINDOW;
use super::error::invalid;
use super::IntentError;

/// One observation of the user's input: where the hand is and how it moves.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    /// Sequence number of the pose it came from.
    pub seq: u64,
    /// Capture time, seconds (any origin; only differences are used).
    pub time: f64,
    pub position: DVec3,
    /// Observed velocity ξ̇_t (from the device, or by finite differences).
    pub velocity: DVec3,
}

/// The latest N observations, oldest first.
#[derive(Debug, Clone)]
pub struct Window {
    buf: Vec<Observation>,
    head: usize,
    len: usize,
}

impl Window {
    /// A window of capacity `n`, refusing a size no predictor can use (field `window`):
    /// below 2 there is no direction to compare, above [`MAX_WINDOW`] the allocation is
    /// unbounded. The checked constructor for sizes that come from a user.
    pub fn try_new(n: usize) -> Result<Self, IntentError> {
        if !(2..=MAX_WINDOW).contains(&n) {
            return Err(invalid(
                "window",
                format!("must be in 2..={MAX_WINDOW}, got {n}"),
            ));
        }
        Ok(Self::new(n))
    }

    /// A window of capacity `n`, for a size already checked ([`PredictorConfig::validate`]
    /// or [`Window::try_new`]).
    ///
    /// # Panics
    ///
    /// If `n < 2`. It used to be enlarged to 2 silently, which ran a different predictor
    /// than the one configured; a size that comes from a user goes through the checks.
    ///
    /// [`PredictorConfig::validate`]: super::PredictorConfig::validate
    pub fn new(n: usize) -> Self {
        assert!(
            n >= 2,
            "a window needs at least 2 observations, got {n} (check the config first)"
        );
        Self {
            buf: vec![Observation::default(); n],
            head: 0,
            len: 0,
        }
    }

    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True once N observations have been seen since the last clear.
    pub fn is_full(&self) -> bool {
        self.len == self.buf.len()
    }

    /// Appends the newest observation, dropping the oldest when full. Never allocates.
    pub fn push(&mut self, obs: Observation) {
        let cap = self.buf.len();
        let idx = (self.head + self.len) % cap;
        self.buf[idx] = obs;
        if self.len < cap {
            self.len += 1;
        } else {
            self.head = (self.head + 1) % cap;
        }
    }

    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// The i-th observation, 0 = oldest.
    pub fn get(&self, i: usize) -> Option<&Observation> {
        (i < self.len).then(|| &self.buf[(self.head + i) % self.buf.len()])
    }

    /// U_{T−(N−1)}, the oldest observation in the window.
    pub fn first(&self) -> Option<&Observation> {
        self.get(0)
    }

    /// U_T, the newest observation.
    pub fn latest(&self) -> Option<&Observation> {
        self.len.checked_sub(1).and_then(|i| self.get(i))
    }

    /// Oldest to newest.
    pub fn iter(&self) -> impl ExactSizeIterator<Item = &Observation> + '_ {
        (0..self.len).map(move |i| &self.buf[(self.head + i) % self.buf.len()])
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
    fn keeps_latest_n_oldest_first() {
        let mut w = Window::new(3);
        for s in 0..5 {
            w.push(obs(s));
        }
        assert!(w.is_full());
        let seqs: Vec<u64> = w.iter().map(|o| o.seq).collect();
        assert_eq!(seqs, vec![2, 3, 4]);
        assert_eq!(w.first().map(|o| o.seq), Some(2));
        assert_eq!(w.latest().map(|o| o.seq), Some(4));
    }

    #[test]
    fn partial_and_cleared() {
        let mut w = Window::new(4);
        assert!(w.latest().is_none());
        w.push(obs(7));
        assert_eq!(w.len(), 1);
        assert!(!w.is_full());
        w.clear();
        assert!(w.is_empty());
    }

    #[test]
    fn sizes_no_predictor_can_use_are_refused_naming_the_window() {
        for n in [0, 1, MAX_WINDOW + 1] {
            match Window::try_new(n) {
                Err(IntentError::InvalidConfig { field, .. }) => assert_eq!(field, "window"),
                other => panic!("window {n}: {other:?}"),
            }
        }
        assert_eq!(Window::try_new(2).map(|w| w.capacity()), Ok(2));
    }

    #[test]
    #[should_panic(expected = "at least 2 observations")]
    fn an_unchecked_window_of_one_is_a_bug_not_a_silent_two() {
        let _ = Window::new(1);
    }
}
