//! Preprocessing as SEDS does it, each step optional: select demonstrations by index, smooth,
//! trim near-still samples at both ends, shift so each demonstration ends at the origin,
//! sub-sample. The same [`Preprocessing`] prepares training data and, later, test data, so a
//! model is always evaluated on data prepared like the data it learned from.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::demos::{DemoSet, Demonstration};
use super::{BehaviorError, LearnConfigError};

/// How the demonstrations were prepared before learning (recorded so a model can be
/// reproduced and so evaluation can prepare test data the same way).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Preprocessing {
    /// Moving-average window (samples) applied to positions; 1 disables smoothing.
    pub smoothing_window: usize,
    /// Samples slower than this fraction of the demonstration's peak speed are trimmed at both ends.
    pub trim_speed_fraction: f64,
    /// Shift each demonstration so its last point is the origin.
    pub shift_to_origin: bool,
    /// Keep every n-th sample.
    pub subsample: usize,
    /// Indices of the demonstrations used, inclusive range; `None` for all.
    pub train_demos: Option<(usize, usize)>,
    /// Length unit of positions, as given by the user (informational).
    pub length_unit: String,
}

impl Default for Preprocessing {
    fn default() -> Self {
        Self {
            smoothing_window: 1,
            trim_speed_fraction: 0.0,
            shift_to_origin: true,
            subsample: 1,
            train_demos: None,
            length_unit: "mm".into(),
        }
    }
}

/// Parses an inclusive index range `A-B` (or a single index `A`), as `--train-demos` takes it.
pub fn parse_range(text: &str) -> Result<(usize, usize), String> {
    let t = text.trim();
    let (a, b) = match t.split_once('-') {
        Some((a, b)) => (a.trim(), b.trim()),
        None => (t, t),
    };
    let a: usize = a
        .parse()
        .map_err(|_| format!("{text:?} is not a range A-B of demonstration indices"))?;
    let b: usize = b
        .parse()
        .map_err(|_| format!("{text:?} is not a range A-B of demonstration indices"))?;
    if a > b {
        return Err(format!("range {text:?} is empty (first index after last)"));
    }
    Ok((a, b))
}

/// The demonstrations whose index lies in `range` (all when `None`); an error when none does.
pub fn select(set: &DemoSet, range: Option<(usize, usize)>) -> Result<DemoSet, BehaviorError> {
    let Some((first, last)) = range else {
        return Ok(set.clone());
    };
    let demos: Vec<Demonstration> = set
        .demos
        .iter()
        .filter(|d| d.index >= first && d.index <= last)
        .cloned()
        .collect();
    if demos.is_empty() {
        let have: Vec<String> = set.demos.iter().map(|d| d.index.to_string()).collect();
        return Err(BehaviorError::DemoSelection {
            first,
            last,
            reason: format!(
                "no demonstration has an index in this range (the file has {})",
                have.join(",")
            ),
        });
    }
    Ok(DemoSet {
        dim: set.dim,
        demos,
        warnings: set.warnings.clone(),
    })
}

/// Checks that the options make sense before any work is done; fields are named as in
/// [`LearnOptions`](super::LearnOptions) (`preprocessing.…`).
pub fn validate(p: &Preprocessing) -> Result<(), LearnConfigError> {
    if p.smoothing_window == 0 {
        return Err(LearnConfigError::new(
            "preprocessing.smoothing_window",
            "must be at least 1 (1 = no smoothing)",
        ));
    }
    if p.subsample == 0 {
        return Err(LearnConfigError::new(
            "preprocessing.subsample",
            "must be at least 1 (1 = every sample)",
        ));
    }
    if !(p.trim_speed_fraction.is_finite() && (0.0..1.0).contains(&p.trim_speed_fraction)) {
        return Err(LearnConfigError::new(
            "preprocessing.trim_speed_fraction",
            format!("must lie in [0, 1), got {}", p.trim_speed_fraction),
        ));
    }
    if let Some((first, last)) = p.train_demos {
        if first > last {
            return Err(LearnConfigError::new(
                "preprocessing.train_demos",
                format!("range {first}-{last} is empty (first index after last)"),
            ));
        }
    }
    Ok(())
}

/// Applies every step of `p` to the selected demonstrations.
pub fn preprocess(set: &DemoSet, p: &Preprocessing) -> Result<DemoSet, BehaviorError> {
    validate(p)?;
    let selected = select(set, p.train_demos)?;
    let demos = selected
        .demos
        .iter()
        .map(|d| prepare_one(d, p))
        .collect::<Vec<_>>();
    Ok(DemoSet {
        dim: selected.dim,
        demos,
        warnings: selected.warnings,
    })
}

fn prepare_one(d: &Demonstration, p: &Preprocessing) -> Demonstration {
    let mut positions = moving_average(&d.positions, p.smoothing_window);
    let mut velocities = moving_average(&d.velocities, p.smoothing_window);
    let mut times = d.times.clone();
    if p.trim_speed_fraction > 0.0 {
        let (a, b) = trim_bounds(&velocities, p.trim_speed_fraction);
        positions = positions[a..b].to_vec();
        velocities = velocities[a..b].to_vec();
        times = times[a..b].to_vec();
    }
    if p.shift_to_origin {
        if let Some(&end) = positions.last() {
            positions.iter_mut().for_each(|x| *x -= end);
        }
    }
    if p.subsample > 1 {
        let keep = |v: &[DVec3]| v.iter().step_by(p.subsample).copied().collect::<Vec<_>>();
        positions = keep(&positions);
        velocities = keep(&velocities);
        times = times.iter().step_by(p.subsample).copied().collect();
    }
    Demonstration {
        index: d.index,
        times,
        positions,
        velocities,
    }
}

/// Centred moving average; the window shrinks at the ends so the end points stay put.
fn moving_average(v: &[DVec3], window: usize) -> Vec<DVec3> {
    if window <= 1 || v.len() < 3 {
        return v.to_vec();
    }
    let half = window / 2;
    let n = v.len();
    (0..n)
        .map(|i| {
            let h = half.min(i).min(n - 1 - i);
            let s: DVec3 = v[i - h..=i + h].iter().copied().sum();
            s / (2 * h + 1) as f64
        })
        .collect()
}

/// The range of samples left after trimming those slower than `fraction` × peak speed at
/// both ends; always keeps at least 3 samples.
fn trim_bounds(velocities: &[DVec3], fraction: f64) -> (usize, usize) {
    let n = velocities.len();
    let peak = velocities.iter().map(|v| v.length()).fold(0.0, f64::max);
    let thr = fraction * peak;
    let mut a = 0;
    while a < n && velocities[a].length() < thr {
        a += 1;
    }
    let mut b = n;
    while b > a && velocities[b - 1].length() < thr {
        b -= 1;
    }
    if b < a + 3 {
        (0, n)
    } else {
        // Keep the last (still) sample: it is the target the shift moves to the origin.
        (a, (b + 1).min(n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn demo(index: usize, n: usize) -> Demonstration {
        let times: Vec<f64> = (0..n).map(|i| i as f64 * 0.1).collect();
        let positions: Vec<DVec3> = (0..n)
            .map(|i| DVec3::new(10.0 - i as f64, 5.0, 0.0))
            .collect();
        let mut velocities = vec![DVec3::new(-10.0, 0.0, 0.0); n];
        velocities[0] = DVec3::ZERO;
        velocities[n - 1] = DVec3::ZERO;
        Demonstration {
            index,
            times,
            positions,
            velocities,
        }
    }

    #[test]
    fn ranges_parse_and_reject() {
        assert_eq!(parse_range("0-3"), Ok((0, 3)));
        assert_eq!(parse_range(" 4 "), Ok((4, 4)));
        assert!(parse_range("3-1").is_err());
        assert!(parse_range("a-b").is_err());
    }

    #[test]
    fn shift_subsample_select_and_trim() {
        let set = DemoSet {
            dim: 2,
            demos: vec![demo(0, 11), demo(1, 11), demo(2, 11)],
            warnings: vec![],
        };
        let p = Preprocessing {
            train_demos: Some((1, 2)),
            subsample: 2,
            trim_speed_fraction: 0.5,
            ..Preprocessing::default()
        };
        let out = preprocess(&set, &p).unwrap();
        assert_eq!(out.demos.len(), 2);
        assert_eq!(out.demos[0].index, 1);
        let d = &out.demos[0];
        // Trimmed the still first sample (kept the still last one), shifted, every 2nd kept.
        assert_eq!(d.positions.len(), 5);
        assert_eq!(d.positions[0], DVec3::new(9.0, 0.0, 0.0));
        let none = Preprocessing {
            train_demos: Some((5, 9)),
            ..Preprocessing::default()
        };
        assert!(matches!(
            preprocess(&set, &none),
            Err(BehaviorError::DemoSelection { .. })
        ));
    }

    #[test]
    fn smoothing_keeps_ends_and_averages() {
        let v = vec![
            DVec3::ZERO,
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::ZERO,
            DVec3::new(3.0, 0.0, 0.0),
        ];
        let s = moving_average(&v, 3);
        assert_eq!(s[0], v[0]);
        assert_eq!(s[3], v[3]);
        assert!((s[1].x - 1.0).abs() < 1e-12);
    }
}
