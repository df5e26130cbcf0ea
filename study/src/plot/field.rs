//! Streamlines of a planar vector field, evenly spaced: seeds on a grid, each traced both ways
//! with RK4 in arc length until it leaves the box, stalls, reaches the attractor or runs into
//! another line (an occupancy grid keeps lines apart, after Jobard & Lefer 1997). Pure
//! geometry, so it is tested without drawing.

/// An axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl Bounds {
    /// The smallest box holding all points (None for no points).
    pub fn around(points: impl IntoIterator<Item = [f64; 2]>) -> Option<Self> {
        let mut it = points
            .into_iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite());
        let first = it.next()?;
        Some(it.fold(
            Self {
                min: first,
                max: first,
            },
            |b, p| Self {
                min: [b.min[0].min(p[0]), b.min[1].min(p[1])],
                max: [b.max[0].max(p[0]), b.max[1].max(p[1])],
            },
        ))
    }

    pub fn width(&self) -> f64 {
        self.max[0] - self.min[0]
    }

    pub fn height(&self) -> f64 {
        self.max[1] - self.min[1]
    }

    /// Grown by `fraction` of its larger side on every edge; a degenerate box becomes square.
    pub fn padded(&self, fraction: f64) -> Self {
        let side = self.width().max(self.height());
        let side = if side > 0.0 { side } else { 1.0 };
        let half = [
            (self.width().max(0.05 * side)) / 2.0 + fraction * side,
            (self.height().max(0.05 * side)) / 2.0 + fraction * side,
        ];
        let c = [
            (self.min[0] + self.max[0]) / 2.0,
            (self.min[1] + self.max[1]) / 2.0,
        ];
        Self {
            min: [c[0] - half[0], c[1] - half[1]],
            max: [c[0] + half[0], c[1] + half[1]],
        }
    }

    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.min[0] && p[0] <= self.max[0] && p[1] >= self.min[1] && p[1] <= self.max[1]
    }
}

/// How dense the streamlines are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StreamOptions {
    /// Seeds per axis; also sets the spacing between lines (about 1/seeds of the box).
    pub density: usize,
    /// Where lines end (the attractor).
    pub attractor: [f64; 2],
}

impl Default for StreamOptions {
    fn default() -> Self {
        Self {
            density: 24,
            attractor: [0.0, 0.0],
        }
    }
}

/// Traces evenly spaced streamlines of `field` over `bounds`. Each line runs in the
/// direction of the flow (its last point is downstream).
pub fn streamlines(
    field: &dyn Fn([f64; 2]) -> [f64; 2],
    bounds: &Bounds,
    opts: &StreamOptions,
) -> Vec<Vec<[f64; 2]>> {
    let n = opts.density.max(2);
    let cells = 2 * n;
    let cell = [
        bounds.width() / cells as f64,
        bounds.height() / cells as f64,
    ];
    let step = 0.25 * cell[0].min(cell[1]);
    if step.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Vec::new();
    }
    let max_steps = 40 * cells;
    let mut owner: Vec<u32> = vec![0; cells * cells];
    let cell_of = |p: [f64; 2]| -> Option<usize> {
        if !bounds.contains(p) {
            return None;
        }
        let i = (((p[0] - bounds.min[0]) / cell[0]) as usize).min(cells - 1);
        let j = (((p[1] - bounds.min[1]) / cell[1]) as usize).min(cells - 1);
        Some(j * cells + i)
    };
    let dir = |p: [f64; 2], sign: f64| -> Option<[f64; 2]> {
        let v = field(p);
        let s = (v[0] * v[0] + v[1] * v[1]).sqrt();
        (s.is_finite() && s > 1e-12).then(|| [sign * v[0] / s, sign * v[1] / s])
    };
    let rk4 = |p: [f64; 2], sign: f64| -> Option<[f64; 2]> {
        let at = |q: [f64; 2], k: [f64; 2], h: f64| [q[0] + h * k[0], q[1] + h * k[1]];
        let k1 = dir(p, sign)?;
        let k2 = dir(at(p, k1, step / 2.0), sign)?;
        let k3 = dir(at(p, k2, step / 2.0), sign)?;
        let k4 = dir(at(p, k3, step), sign)?;
        Some([
            p[0] + step / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            p[1] + step / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ])
    };
    let near_attractor = |p: [f64; 2]| {
        let (dx, dy) = (p[0] - opts.attractor[0], p[1] - opts.attractor[1]);
        (dx * dx + dy * dy).sqrt() < 2.0 * step
    };

    let mut lines = Vec::new();
    let mut id = 0u32;
    for sj in 0..n {
        for si in 0..n {
            let seed = [
                bounds.min[0] + (si as f64 + 0.5) * bounds.width() / n as f64,
                bounds.min[1] + (sj as f64 + 0.5) * bounds.height() / n as f64,
            ];
            let Some(c) = cell_of(seed) else { continue };
            if owner[c] != 0 {
                continue;
            }
            id += 1;
            let mut halves: [Vec<[f64; 2]>; 2] = [vec![seed], vec![seed]];
            for (half, sign) in halves.iter_mut().zip([1.0, -1.0]) {
                let mut p = seed;
                for _ in 0..max_steps {
                    if sign > 0.0 && near_attractor(p) {
                        break;
                    }
                    let Some(q) = rk4(p, sign) else { break };
                    let Some(c) = cell_of(q) else { break };
                    if owner[c] != 0 && owner[c] != id {
                        break;
                    }
                    half.push(q);
                    p = q;
                }
            }
            let [forward, backward] = halves;
            let mut line: Vec<[f64; 2]> = backward.into_iter().rev().collect();
            line.extend(forward.into_iter().skip(1));
            if line.len() < 4 {
                continue;
            }
            for p in &line {
                if let Some(c) = cell_of(*p) {
                    owner[c] = id;
                }
            }
            lines.push(line);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sink(p: [f64; 2]) -> [f64; 2] {
        [-p[0] - 0.5 * p[1], 0.5 * p[0] - p[1]]
    }

    #[test]
    fn lines_follow_the_flow_and_stay_in_the_box() {
        let b = Bounds {
            min: [-1.0, -1.0],
            max: [1.0, 1.0],
        };
        let lines = streamlines(&sink, &b, &StreamOptions::default());
        assert!(lines.len() > 10, "{} lines", lines.len());
        for l in &lines {
            assert!(l.iter().all(|p| b.contains(*p)));
            // Downstream is closer to the attractor for this contracting field.
            let r = |p: &[f64; 2]| p[0].hypot(p[1]);
            assert!(r(l.last().unwrap()) < r(&l[0]), "{:?}", (l[0], l.last()));
            // Consecutive segments point along the field.
            for w in l.windows(2) {
                let d = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
                let f = sink(w[0]);
                assert!(d[0] * f[0] + d[1] * f[1] > 0.0);
            }
        }
        // Lines that reach the centre end at the attractor.
        let ends_near = lines
            .iter()
            .filter(|l| l.last().unwrap()[0].hypot(l.last().unwrap()[1]) < 0.1)
            .count();
        assert!(ends_near >= 1);
    }

    #[test]
    fn lines_are_spread_over_the_box() {
        let b = Bounds {
            min: [0.0, 0.0],
            max: [4.0, 2.0],
        };
        let lines = streamlines(
            &|p| sink([p[0] - 2.0, p[1] - 1.0]),
            &b,
            &StreamOptions {
                density: 12,
                attractor: [2.0, 1.0],
            },
        );
        let mut quadrants = [false; 4];
        for p in lines.iter().flatten() {
            quadrants[usize::from(p[0] > 2.0) + 2 * usize::from(p[1] > 1.0)] = true;
        }
        assert_eq!(quadrants, [true; 4]);
    }

    #[test]
    fn zero_field_and_empty_box_give_no_lines() {
        let b = Bounds {
            min: [0.0, 0.0],
            max: [1.0, 1.0],
        };
        assert!(streamlines(&|_| [0.0, 0.0], &b, &StreamOptions::default()).is_empty());
        let flat = Bounds {
            min: [0.0, 0.0],
            max: [1.0, 0.0],
        };
        assert!(streamlines(&sink, &flat, &StreamOptions::default()).is_empty());
    }

    #[test]
    fn padding_keeps_the_centre_and_fixes_degenerate_boxes() {
        let b = Bounds::around([[1.0, 1.0]]).unwrap().padded(0.1);
        assert!(b.width() > 0.0 && b.height() > 0.0 && b.contains([1.0, 1.0]));
        assert!(Bounds::around(std::iter::empty()).is_none());
    }
}
