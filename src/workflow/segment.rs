//! Cutting a stream of hand poses into demonstrations, one per approach, for `record`.
//!
//! Two ways to tell where an approach starts and ends:
//! - **Button**: the operator holds a device button (one bit of `HandPose.buttons`) while
//!   demonstrating. Exact, and the way to go with a real device.
//! - **Rest**: an approach ends when the hand comes to rest at its goal (stays within a
//!   radius for a dwell time), which is how SEDS demonstrations look (they converge to the
//!   target). It starts where the hand last stopped: leaving the previous rest, or a
//!   momentary stop on the way (the hand turning back at a cube before heading for a bin),
//!   so a return between approaches is not part of the next one.
//!
//! Pure state machine over (time, position, buttons); the IPC shell feeds it.

use glam::DVec3;

/// How approaches are delimited.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentMode {
    /// Recording while bit `bit` of the buttons is set.
    Button { bit: u32 },
    /// An approach ends when the hand stays within `radius` (m) for `dwell_s`; a stop is a
    /// sample slower than `speed` (m/s). With `dwell_s` = 0 every stop ends an approach (for
    /// a hand that turns back at the goal without pausing, like the simulated user); the
    /// caller then tells approaches from returns by where they end.
    Rest {
        radius: f64,
        dwell_s: f64,
        speed: f64,
    },
}

/// Segmentation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentOptions {
    pub mode: SegmentMode,
    /// Shorter demonstrations are discarded (noise, a twitch of the hand).
    pub min_samples: usize,
    /// Demonstrations whose path is shorter than this (m) are discarded.
    pub min_length: f64,
    /// A larger gap between poses (lost poses, a paused device) discards the approach in
    /// progress rather than bridging it with a straight line.
    pub max_gap_s: f64,
}

impl Default for SegmentOptions {
    fn default() -> Self {
        Self {
            mode: SegmentMode::Rest {
                radius: 0.01,
                dwell_s: 0.2,
                speed: 0.02,
            },
            min_samples: 10,
            min_length: 0.05,
            max_gap_s: 0.5,
        }
    }
}

impl SegmentOptions {
    /// Checks that the settings make sense, naming the bad one.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |v: f64| v.is_finite() && v > 0.0;
        match self.mode {
            SegmentMode::Button { bit } if bit >= 32 => {
                return Err(format!("button bit must be 0..=31, got {bit}"))
            }
            SegmentMode::Rest {
                radius,
                dwell_s,
                speed,
            } => {
                if !pos(radius) {
                    return Err(format!("rest radius must be positive, got {radius}"));
                }
                if !(dwell_s.is_finite() && dwell_s >= 0.0) {
                    return Err(format!("rest time must be non-negative, got {dwell_s}"));
                }
                if !pos(speed) {
                    return Err(format!("rest speed must be positive, got {speed}"));
                }
            }
            SegmentMode::Button { .. } => {}
        }
        if self.min_samples < 3 {
            return Err(format!(
                "minimum samples must be at least 3 (learning needs them), got {}",
                self.min_samples
            ));
        }
        if !(self.min_length.is_finite() && self.min_length >= 0.0) {
            return Err(format!(
                "minimum length must be non-negative, got {}",
                self.min_length
            ));
        }
        if !pos(self.max_gap_s) {
            return Err(format!(
                "maximum gap must be positive, got {}",
                self.max_gap_s
            ));
        }
        Ok(())
    }
}

/// A finished demonstration: times (s, from its first sample) and positions.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    pub times: Vec<f64>,
    pub positions: Vec<DVec3>,
}

impl Segment {
    pub fn path_length(&self) -> f64 {
        self.positions.windows(2).map(|w| w[1].distance(w[0])).sum()
    }
}

/// What a pose changed.
#[derive(Debug, Clone, PartialEq)]
pub enum SegmentEvent {
    /// An approach began.
    Started,
    /// The approach in progress was cut at a momentary stop and begins anew there.
    Restarted,
    /// An approach ended and is long enough to keep.
    Finished(Segment),
    /// An approach ended but is not kept, and why.
    Discarded(String),
}

/// Where the segmenter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SegmentState {
    /// Waiting for the first rest or stop (a recording that begins mid-motion does not
    /// produce a partial demonstration).
    Waiting,
    Resting,
    Recording,
}

/// The state machine.
#[derive(Debug, Clone)]
pub struct Segmenter {
    opts: SegmentOptions,
    state: SegmentState,
    buf: Vec<(f64, DVec3)>,
    prev: Option<(f64, DVec3)>,
    /// Rest mode: the candidate stop (index into `buf`, position, time).
    stop: Option<(usize, DVec3, f64)>,
    anchor: DVec3,
}

impl Segmenter {
    pub fn new(opts: SegmentOptions) -> Self {
        let state = match opts.mode {
            SegmentMode::Button { .. } => SegmentState::Resting,
            SegmentMode::Rest { .. } => SegmentState::Waiting,
        };
        Self {
            opts,
            state,
            buf: Vec::new(),
            prev: None,
            stop: None,
            anchor: DVec3::ZERO,
        }
    }

    pub fn state(&self) -> SegmentState {
        self.state
    }

    /// Samples in the approach being recorded.
    pub fn pending(&self) -> usize {
        match self.state {
            SegmentState::Recording => self.buf.len(),
            _ => 0,
        }
    }

    /// Feeds one pose at time `t` (s, monotonic).
    pub fn push(&mut self, t: f64, p: DVec3, buttons: u32) -> Option<SegmentEvent> {
        let prev = self.prev.replace((t, p));
        if let Some((tp, _)) = prev {
            if t - tp > self.opts.max_gap_s && self.state == SegmentState::Recording {
                self.buf.clear();
                self.stop = None;
                self.state = match self.opts.mode {
                    SegmentMode::Button { .. } => SegmentState::Resting,
                    SegmentMode::Rest { .. } => SegmentState::Waiting,
                };
                return Some(SegmentEvent::Discarded(format!(
                    "{:.3} s without poses",
                    t - tp
                )));
            }
            if t <= tp {
                return None; // out of order or repeated: not a usable sample
            }
        }
        match self.opts.mode {
            SegmentMode::Button { bit } => self.push_button(t, p, buttons & (1 << bit) != 0),
            SegmentMode::Rest {
                radius,
                dwell_s,
                speed,
            } => self.push_rest(t, p, prev, radius, dwell_s, speed),
        }
    }

    /// Ends the recording: an approach in progress is discarded (it did not reach its end).
    pub fn finish(&mut self) -> Option<SegmentEvent> {
        if self.state == SegmentState::Recording && !self.buf.is_empty() {
            let n = self.buf.len();
            self.buf.clear();
            self.state = SegmentState::Resting;
            return Some(SegmentEvent::Discarded(format!(
                "approach in progress ({n} samples) had not ended"
            )));
        }
        None
    }

    fn push_button(&mut self, t: f64, p: DVec3, pressed: bool) -> Option<SegmentEvent> {
        match (self.state, pressed) {
            (SegmentState::Recording, true) => {
                self.buf.push((t, p));
                None
            }
            (SegmentState::Recording, false) => {
                self.state = SegmentState::Resting;
                Some(self.close())
            }
            (_, true) => {
                self.state = SegmentState::Recording;
                self.buf.clear();
                self.buf.push((t, p));
                Some(SegmentEvent::Started)
            }
            (_, false) => None,
        }
    }

    fn push_rest(
        &mut self,
        t: f64,
        p: DVec3,
        prev: Option<(f64, DVec3)>,
        radius: f64,
        dwell_s: f64,
        v_stop: f64,
    ) -> Option<SegmentEvent> {
        let speed = match prev {
            Some((tp, pp)) => p.distance(pp) / (t - tp),
            None => f64::INFINITY,
        };
        match self.state {
            SegmentState::Resting => {
                if p.distance(self.anchor) > radius {
                    self.state = SegmentState::Recording;
                    self.buf.clear();
                    if let Some((tp, pp)) = prev {
                        self.buf.push((tp, pp));
                    }
                    self.buf.push((t, p));
                    self.stop = None;
                    return Some(SegmentEvent::Started);
                }
                None
            }
            SegmentState::Waiting | SegmentState::Recording => {
                self.buf.push((t, p));
                if self.stop.is_none() {
                    if speed < v_stop {
                        self.stop = Some((self.buf.len() - 1, p, t));
                    } else {
                        return None;
                    }
                }
                let (i, at, t0) = self.stop?;
                if p.distance(at) > radius {
                    // A momentary stop: the approach begins here.
                    self.buf.drain(..i);
                    self.stop = None;
                    let was = self.state;
                    self.state = SegmentState::Recording;
                    if speed < v_stop {
                        self.stop = Some((self.buf.len() - 1, p, t));
                    }
                    return Some(if was == SegmentState::Waiting {
                        SegmentEvent::Started
                    } else {
                        SegmentEvent::Restarted
                    });
                }
                if t - t0 >= dwell_s {
                    // At rest: the approach ends here (its slow tail converging on the goal
                    // is part of it).
                    let was = self.state;
                    self.state = SegmentState::Resting;
                    self.anchor = at;
                    self.stop = None;
                    if was == SegmentState::Waiting {
                        self.buf.clear();
                        return None;
                    }
                    return Some(self.close());
                }
                None
            }
        }
    }

    fn close(&mut self) -> SegmentEvent {
        let samples = std::mem::take(&mut self.buf);
        let t0 = samples.first().map_or(0.0, |s| s.0);
        let seg = Segment {
            times: samples.iter().map(|s| s.0 - t0).collect(),
            positions: samples.iter().map(|s| s.1).collect(),
        };
        if seg.positions.len() < self.opts.min_samples {
            return SegmentEvent::Discarded(format!(
                "{} samples, fewer than {}",
                seg.positions.len(),
                self.opts.min_samples
            ));
        }
        let len = seg.path_length();
        if len < self.opts.min_length {
            return SegmentEvent::Discarded(format!(
                "path of {len:.3} m, shorter than {} m",
                self.opts.min_length
            ));
        }
        SegmentEvent::Finished(seg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.02;

    /// Feeds positions at 50 Hz from time `t0`; returns the finished segments and events.
    fn feed(
        s: &mut Segmenter,
        t0: f64,
        poses: &[(DVec3, u32)],
    ) -> (Vec<Segment>, Vec<SegmentEvent>) {
        let mut done = Vec::new();
        let mut events = Vec::new();
        for (i, (p, b)) in poses.iter().enumerate() {
            if let Some(e) = s.push(t0 + i as f64 * DT, *p, *b) {
                if let SegmentEvent::Finished(seg) = &e {
                    done.push(seg.clone());
                }
                events.push(e);
            }
        }
        (done, events)
    }

    /// An exponential approach from `a` to `b` (like a SEDS rollout), `n` samples.
    fn approach(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
        (0..n)
            .map(|i| b + (a - b) * (-(i as f64) * 0.08).exp())
            .collect()
    }

    /// A minimum-jerk move from `a` to `b` in `n` samples (ends at rest, starts at rest).
    fn min_jerk(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
        (1..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                a + (b - a) * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5))
            })
            .collect()
    }

    fn still(p: DVec3, n: usize) -> Vec<DVec3> {
        vec![p; n]
    }

    fn no_buttons(v: Vec<DVec3>) -> Vec<(DVec3, u32)> {
        v.into_iter().map(|p| (p, 0)).collect()
    }

    #[test]
    fn rest_mode_cuts_approaches_and_drops_the_returns() {
        let bin = DVec3::new(0.2, 0.0, 0.1);
        let cube1 = DVec3::new(0.05, -0.45, 0.02);
        let cube2 = DVec3::new(0.35, -0.3, 0.02);
        let mut path = Vec::new();
        // Starts mid-motion (no partial demonstration), then: rest, approach, return to a
        // cube (momentary stop there), approach, rest.
        path.extend(min_jerk(cube2, cube1, 25).into_iter().skip(10));
        path.extend(still(cube1, 20));
        path.extend(approach(cube1, bin, 100));
        path.extend(min_jerk(bin, cube2, 25));
        path.extend(approach(cube2, bin, 100));
        path.extend(still(bin, 20));
        let mut s = Segmenter::new(SegmentOptions::default());
        let (done, events) = feed(&mut s, 0.0, &no_buttons(path));
        assert_eq!(done.len(), 2, "{events:?}");
        for seg in &done {
            assert!(seg.positions.last().unwrap().distance(bin) < 0.01);
            assert_eq!(seg.times[0], 0.0);
            assert!(seg.times.windows(2).all(|w| w[1] > w[0]));
        }
        assert!(done[0].positions[0].distance(cube1) < 1e-9);
        // The second starts at the cube the return stopped at, not at the bin.
        assert!(
            done[1].positions[0].distance(cube2) < 0.01,
            "{}",
            done[1].positions[0]
        );
        assert!(events.contains(&SegmentEvent::Restarted));
        assert_eq!(s.state(), SegmentState::Resting);
    }

    /// Without a pause at the goal: every stop ends a segment, returns included.
    #[test]
    fn zero_dwell_ends_at_every_stop() {
        let bin = DVec3::new(0.2, 0.0, 0.1);
        let cube = DVec3::new(0.05, -0.45, 0.02);
        let mut path = still(cube, 3);
        path.extend(approach(cube, bin, 40)); // ends 1-2 cm short, still moving a little
        path.push(*path.last().unwrap()); // the turn: one sample without motion
        path.extend(min_jerk(*path.last().unwrap(), cube, 25));
        path.extend(approach(cube, bin, 40));
        path.push(*path.last().unwrap());
        let mut s = Segmenter::new(SegmentOptions {
            mode: SegmentMode::Rest {
                radius: 0.01,
                dwell_s: 0.0,
                speed: 0.02,
            },
            ..SegmentOptions::default()
        });
        let (done, events) = feed(&mut s, 0.0, &no_buttons(path));
        assert_eq!(done.len(), 3, "approach, return, approach: {events:?}");
        assert!(done[0].positions.last().unwrap().distance(bin) < 0.05);
        assert!(done[1].positions.last().unwrap().distance(cube) < 0.01);
        assert!(done[2].positions[0].distance(cube) < 0.01);
    }

    #[test]
    fn button_mode_records_while_held() {
        let a = DVec3::ZERO;
        let b = DVec3::new(0.3, 0.1, 0.0);
        let mut poses: Vec<(DVec3, u32)> = still(a, 5).into_iter().map(|p| (p, 0)).collect();
        poses.extend(approach(a, b, 60).into_iter().map(|p| (p, 0b100)));
        poses.extend(still(b, 5).into_iter().map(|p| (p, 0)));
        poses.extend(approach(b, a, 4).into_iter().map(|p| (p, 0b100))); // too short
        poses.push((a, 0));
        let mut s = Segmenter::new(SegmentOptions {
            mode: SegmentMode::Button { bit: 2 },
            ..SegmentOptions::default()
        });
        let (done, events) = feed(&mut s, 1.0, &poses);
        assert_eq!(done.len(), 1);
        assert_eq!(done[0].positions.len(), 60);
        assert!(
            matches!(events.last(), Some(SegmentEvent::Discarded(r)) if r.contains("4 samples"))
        );
    }

    #[test]
    fn gaps_short_paths_and_unfinished_approaches_are_discarded() {
        let a = DVec3::ZERO;
        let b = DVec3::new(0.3, 0.0, 0.0);
        let mut s = Segmenter::new(SegmentOptions::default());
        feed(&mut s, 0.0, &no_buttons(still(a, 20)));
        assert_eq!(s.state(), SegmentState::Resting);
        let (_, ev) = feed(&mut s, 1.0, &no_buttons(approach(a, b, 30)));
        assert_eq!(ev, vec![SegmentEvent::Started]);
        assert!(s.pending() > 0);
        // Two seconds without poses.
        let e = s.push(4.0, b, 0);
        assert!(matches!(e, Some(SegmentEvent::Discarded(r)) if r.contains("without poses")));
        assert_eq!(s.state(), SegmentState::Waiting);

        // A 2 cm twitch between two rests is not a demonstration.
        let mut s = Segmenter::new(SegmentOptions::default());
        let mut path = still(a, 20);
        path.extend(approach(a, DVec3::new(0.02, 0.0, 0.0), 40));
        path.extend(still(DVec3::new(0.02, 0.0, 0.0), 20));
        let (done, ev) = feed(&mut s, 0.0, &no_buttons(path));
        assert!(done.is_empty());
        assert!(
            ev.iter()
                .any(|e| matches!(e, SegmentEvent::Discarded(r) if r.contains("path of"))),
            "{ev:?}"
        );

        let mut s = Segmenter::new(SegmentOptions::default());
        let mut path = still(a, 20);
        path.extend(approach(a, b, 10));
        feed(&mut s, 0.0, &no_buttons(path));
        assert!(matches!(s.finish(), Some(SegmentEvent::Discarded(_))));
        assert_eq!(s.finish(), None);
    }

    #[test]
    fn options_are_validated() {
        assert!(SegmentOptions::default().validate().is_ok());
        let bad = |mode| SegmentOptions {
            mode,
            ..SegmentOptions::default()
        };
        assert!(bad(SegmentMode::Button { bit: 32 }).validate().is_err());
        assert!(bad(SegmentMode::Rest {
            radius: 0.0,
            dwell_s: 0.2,
            speed: 0.02
        })
        .validate()
        .unwrap_err()
        .contains("radius"));
        let few = SegmentOptions {
            min_samples: 2,
            ..SegmentOptions::default()
        };
        assert!(few.validate().unwrap_err().contains("at least 3"));
    }
}
