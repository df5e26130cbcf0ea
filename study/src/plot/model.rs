//! `plot model`: what a learned model does, in the manner of the paper's Fig. 3b-c: the
//! vector field f̂ as streamlines, the demonstrations it was learned from, and rollouts from
//! the demonstrations' starts and from new starts, all in the model's frame (target at the
//! origin). A 3-D model is shown as two slices through the target, x-y (z = 0) and x-z
//! (y = 0), with the demonstrations and rollouts projected onto them.

use std::path::Path;

use glam::DVec3;
use plotters::prelude::*;

use super::field::{streamlines, Bounds, StreamOptions};
use super::{draw_err, ensure_font, PlotError, FONT};
use crate::behavior::{DemoSet, Model, RolloutOptions};

/// What the picture shows besides the model.
#[derive(Debug, Clone)]
pub struct ModelPlotOptions {
    /// Streamline seeds per axis.
    pub density: usize,
    /// Title above the picture.
    pub title: String,
    /// Width of one panel in pixels.
    pub panel_width: u32,
}

impl Default for ModelPlotOptions {
    fn default() -> Self {
        Self {
            density: 24,
            title: "learned model".into(),
            panel_width: 900,
        }
    }
}

/// What was drawn, for the caller to report (and tests to check).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelPlotSummary {
    pub panels: usize,
    pub streamlines: usize,
    pub demos: usize,
    pub rollouts: usize,
    /// Rollouts that reached the target within the step limit.
    pub converged: usize,
    /// Largest distance from the target at which a rollout ended.
    pub worst_final_distance: f64,
}

struct Paths {
    demos: Vec<Vec<DVec3>>,
    reproductions: Vec<Vec<DVec3>>,
    new_starts: Vec<Vec<DVec3>>,
}

/// Draws the model plot to a PNG at `out`.
pub fn plot_model(
    model: &Model,
    demos: Option<&DemoSet>,
    opts: &ModelPlotOptions,
    out: &Path,
) -> Result<ModelPlotSummary, PlotError> {
    ensure_font()?;
    let d = model.dim();
    if let Some(set) = demos {
        if set.dim != d {
            return Err(PlotError::Empty(format!(
                "the demonstrations are {}-D but the model is {d}-D",
                set.dim
            )));
        }
    }
    // Demonstrations in the model's frame: each shifted so it ends at the target.
    let shifted: Vec<Vec<DVec3>> = demos
        .map(|set| {
            set.demos
                .iter()
                .filter_map(|demo| {
                    let last = *demo.positions.last()?;
                    let off = if model.preprocessing.shift_to_origin {
                        last
                    } else {
                        DVec3::ZERO
                    };
                    Some(demo.positions.iter().map(|p| *p - off).collect())
                })
                .collect()
        })
        .unwrap_or_default();

    let extent = extent(model, &shifted);
    let gmr = model.gmr();
    let ropts = rollout_options(model, &extent);
    let roll = |s: DVec3| gmr.rollout(s, DVec3::ZERO, &ropts);
    let mut summary = ModelPlotSummary {
        panels: if d == 2 { 1 } else { 2 },
        streamlines: 0,
        demos: shifted.len(),
        rollouts: 0,
        converged: 0,
        worst_final_distance: 0.0,
    };
    let mut paths = Paths {
        demos: shifted.clone(),
        reproductions: Vec::new(),
        new_starts: Vec::new(),
    };
    let new_starts = new_starts(&extent, d);
    for (list, starts) in [
        (
            &mut paths.reproductions,
            shifted.iter().filter_map(|p| p.first().copied()).collect(),
        ),
        (&mut paths.new_starts, new_starts),
    ] {
        for s in starts {
            let r = roll(s);
            summary.rollouts += 1;
            summary.converged += usize::from(r.converged);
            let end = r.points.last().copied().unwrap_or(s);
            summary.worst_final_distance = summary.worst_final_distance.max(end.length());
            list.push(r.points);
        }
    }

    let axes: &[(usize, usize)] = if d == 2 { &[(0, 1)] } else { &[(0, 1), (0, 2)] };
    let names = ["x", "y", "z"];
    let unit = &model.preprocessing.length_unit;
    let pw = opts.panel_width.max(300);
    let ph = pw * 9 / 10;
    let root = BitMapBackend::new(out, (pw * axes.len() as u32, ph + 40)).into_drawing_area();
    let err = draw_err(out);
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let (title_area, body) = root.split_vertically(40);
    title_area
        .draw_text(
            &opts.title,
            &(FONT, 24).into_text_style(&title_area),
            (12, 8),
        )
        .map_err(|e| err(e.to_string()))?;
    let panels = body.split_evenly((1, axes.len()));
    for (pi, (&(ia, ib), area)) in axes.iter().zip(panels.iter()).enumerate() {
        let b2 = Bounds {
            min: [extent.0[ia], extent.0[ib]],
            max: [extent.1[ia], extent.1[ib]],
        };
        let b2 = fit_aspect(&b2, pw as f64 - 90.0, ph as f64 - 90.0);
        let slice = |p: [f64; 2]| {
            let mut v = DVec3::ZERO;
            v[ia] = p[0];
            v[ib] = p[1];
            v
        };
        let field = |p: [f64; 2]| {
            let v = gmr.velocity(slice(p));
            [v[ia], v[ib]]
        };
        let lines = streamlines(
            &field,
            &b2,
            &StreamOptions {
                density: opts.density,
                attractor: [0.0, 0.0],
            },
        );
        summary.streamlines += lines.len();
        let caption = if d == 2 {
            format!(
                "the learned field ({} Gaussian components)",
                gmr.components()
            )
        } else {
            let other = names[3 - ia - ib];
            format!(
                "{}-{} slice through the target ({other} = 0)",
                names[ia], names[ib]
            )
        };
        let mut chart = ChartBuilder::on(area)
            .caption(caption, (FONT, 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(b2.min[0]..b2.max[0], b2.min[1]..b2.max[1])
            .map_err(|e| err(e.to_string()))?;
        chart
            .configure_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .x_desc(format!("{} ({unit})", names[ia]))
            .y_desc(format!("{} ({unit})", names[ib]))
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 15))
            .draw()
            .map_err(|e| err(e.to_string()))?;

        let grey = RGBColor(150, 150, 150);
        let arrow_len = 0.012 * b2.width().max(b2.height());
        for (li, line) in lines.iter().enumerate() {
            let series = chart
                .draw_series(LineSeries::new(
                    line.iter().map(|p| (p[0], p[1])),
                    grey.stroke_width(1),
                ))
                .map_err(|e| err(e.to_string()))?;
            if li == 0 && pi == 0 {
                series
                    .label("streamlines of the learned field")
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], grey.stroke_width(1))
                    });
            }
            let m = line.len() / 2;
            let (a, b) = (line[m.saturating_sub(1)], line[m]);
            chart
                .draw_series(std::iter::once(arrow_head(a, b, arrow_len, grey)))
                .map_err(|e| err(e.to_string()))?;
        }

        let project = |p: &DVec3| (p[ia], p[ib]);
        let in_view = |p: &(f64, f64)| b2.contains([p.0, p.1]);
        let red = RGBColor(215, 40, 40);
        for (i, demo) in paths.demos.iter().enumerate() {
            let s = chart
                .draw_series(
                    demo.iter()
                        .map(project)
                        .filter(in_view)
                        .map(|p| Circle::new(p, 2, red.filled())),
                )
                .map_err(|e| err(e.to_string()))?;
            if i == 0 && pi == 0 {
                s.label("demonstrations")
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, red.filled()));
            }
        }
        for (set, color, label) in [
            (
                &paths.reproductions,
                BLACK,
                "rollouts from the demonstrations' starts",
            ),
            (
                &paths.new_starts,
                RGBColor(30, 90, 200),
                "rollouts from new starts",
            ),
        ] {
            for (i, path) in set.iter().enumerate() {
                let runs = clip_runs(path.iter().map(project), &b2);
                let s = chart
                    .draw_series(
                        runs.into_iter()
                            .map(|run| PathElement::new(run, color.stroke_width(2))),
                    )
                    .map_err(|e| err(e.to_string()))?;
                if i == 0 && pi == 0 {
                    s.label(label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
                if let Some(start) = path.first() {
                    chart
                        .draw_series(std::iter::once(Circle::new(
                            project(start),
                            5,
                            color.stroke_width(2),
                        )))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
        }
        let target = chart
            .draw_series(std::iter::once(Cross::new(
                (0.0, 0.0),
                8,
                BLACK.stroke_width(3),
            )))
            .map_err(|e| err(e.to_string()))?;
        if pi == 0 {
            target
                .label("target")
                .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperLeft)
                .label_font((FONT, 14))
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(180, 180, 180))
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(summary)
}

/// The 3-D box to show: the demonstrations and the target, or without demonstrations the
/// model's Gaussians (μ ± 2σ) and the target; padded so the flow around them is visible.
fn extent(model: &Model, demos: &[Vec<DVec3>]) -> (DVec3, DVec3) {
    let d = model.dim();
    let mut lo = DVec3::ZERO;
    let mut hi = DVec3::ZERO;
    let mut grow = |p: DVec3| {
        lo = lo.min(p);
        hi = hi.max(p);
    };
    if demos.iter().any(|x| !x.is_empty()) {
        demos.iter().flatten().for_each(|p| grow(*p));
    } else {
        for c in &model.params.components {
            for j in 0..d {
                let s = 2.0 * c.sigma_x[j * d + j].sqrt();
                let mut p = DVec3::ZERO;
                let mut q = DVec3::ZERO;
                for i in 0..d {
                    p[i] = c.mu_x[i];
                    q[i] = c.mu_x[i];
                }
                p[j] -= s;
                q[j] += s;
                grow(p);
                grow(q);
            }
        }
    }
    let side = (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let pad = DVec3::splat(0.12 * side);
    let (mut lo, mut hi) = (lo - pad, hi + pad);
    if d == 2 {
        lo.z = 0.0;
        hi.z = 0.0;
    }
    (lo, hi)
}

/// Euler steps small enough for the stiffest component, converging to 0.2 % of the view.
fn rollout_options(model: &Model, extent: &(DVec3, DVec3)) -> RolloutOptions {
    let norm = model
        .params
        .components
        .iter()
        .map(|c| c.a.iter().map(|v| v * v).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    let dt = if norm > 0.0 {
        (0.05 / norm).min(0.01)
    } else {
        0.01
    };
    RolloutOptions {
        dt,
        tolerance: 2e-3 * (extent.1 - extent.0).max_element(),
        max_steps: 50_000,
    }
}

/// Starts no demonstration used: the corners and edge midpoints of the view (inset a
/// little), skipping any that lie near the target.
fn new_starts(extent: &(DVec3, DVec3), d: usize) -> Vec<DVec3> {
    let (lo, hi) = extent;
    let c = (*lo + *hi) / 2.0;
    let h = (*hi - *lo) / 2.0 * 0.85;
    let mut out = Vec::new();
    let signs: &[(f64, f64, f64)] = if d == 2 {
        &[
            (-1.0, -1.0, 0.0),
            (0.0, -1.0, 0.0),
            (1.0, -1.0, 0.0),
            (1.0, 0.0, 0.0),
            (1.0, 1.0, 0.0),
            (0.0, 1.0, 0.0),
            (-1.0, 1.0, 0.0),
            (-1.0, 0.0, 0.0),
        ]
    } else {
        &[
            (-1.0, -1.0, -1.0),
            (1.0, -1.0, -1.0),
            (-1.0, 1.0, -1.0),
            (1.0, 1.0, -1.0),
            (-1.0, -1.0, 1.0),
            (1.0, -1.0, 1.0),
            (-1.0, 1.0, 1.0),
            (1.0, 1.0, 1.0),
        ]
    };
    let side = (*hi - *lo).max_element();
    for &(sx, sy, sz) in signs {
        let p = c + DVec3::new(sx, sy, sz) * h;
        if p.length() > 0.15 * side {
            out.push(p);
        }
    }
    out
}

/// The parts of a path inside the view (plotters does not clip to the plotting area).
fn clip_runs(path: impl Iterator<Item = (f64, f64)>, b: &Bounds) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for p in path {
        if b.contains([p.0, p.1]) {
            if let Some(r) = runs.last_mut() {
                r.push(p);
            }
        } else if runs.last().is_some_and(|r| !r.is_empty()) {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| r.len() > 1);
    runs
}

/// Widens the shorter side so one unit is as long on both axes.
fn fit_aspect(b: &Bounds, w_px: f64, h_px: f64) -> Bounds {
    let (w, h) = (b.width(), b.height());
    let want = w_px / h_px;
    let (nw, nh) = if w / h > want {
        (w, w / want)
    } else {
        (h * want, h)
    };
    let c = [(b.min[0] + b.max[0]) / 2.0, (b.min[1] + b.max[1]) / 2.0];
    Bounds {
        min: [c[0] - nw / 2.0, c[1] - nh / 2.0],
        max: [c[0] + nw / 2.0, c[1] + nh / 2.0],
    }
}

fn arrow_head(a: [f64; 2], b: [f64; 2], len: f64, color: RGBColor) -> PathElement<(f64, f64)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let n = (dx * dx + dy * dy).sqrt().max(f64::MIN_POSITIVE);
    let (ux, uy) = (dx / n, dy / n);
    let back = |angle: f64| {
        let (s, c) = angle.sin_cos();
        (
            b[0] - len * (c * ux - s * uy),
            b[1] - len * (s * ux + c * uy),
        )
    };
    PathElement::new(
        vec![back(0.45), (b[0], b[1]), back(-0.45)],
        color.stroke_width(1),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{Component, Demonstration, Preprocessing, SedsParams, TrainingReport};

    fn model_3d() -> Model {
        let params = SedsParams {
            dim: 3,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.1, -0.2, 0.05],
                sigma_x: vec![0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.01],
                a: vec![-1.0, 0.2, 0.0, -0.2, -1.5, 0.1, 0.0, -0.1, -2.0],
            }],
        };
        let pre = Preprocessing {
            length_unit: "m".into(),
            ..Preprocessing::default()
        };
        Model::new(params, pre, TrainingReport::default()).unwrap()
    }

    #[test]
    fn three_d_model_is_drawn_as_two_slices() {
        let model = model_3d();
        let g = model.gmr();
        let start = DVec3::new(0.3, -0.4, 0.1);
        let goal = DVec3::new(0.5, 0.5, 0.5);
        let r = g.rollout(start + goal, goal, &RolloutOptions::default());
        let demo = Demonstration {
            index: 0,
            times: (0..r.points.len()).map(|i| i as f64 * 0.01).collect(),
            velocities: vec![DVec3::ZERO; r.points.len()],
            positions: r.points,
        };
        let set = DemoSet {
            dim: 3,
            demos: vec![demo],
            warnings: vec![],
        };
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("m.png");
        let s = plot_model(&model, Some(&set), &ModelPlotOptions::default(), &out).unwrap();
        assert_eq!((s.panels, s.demos), (2, 1));
        assert!(s.streamlines > 20, "{s:?}");
        assert_eq!(s.converged, s.rollouts, "{s:?}");
        assert!(s.rollouts >= 5);
        assert!(std::fs::metadata(&out).unwrap().len() > 10_000);

        let mut flat = set.clone();
        flat.dim = 2;
        assert!(plot_model(&model, Some(&flat), &ModelPlotOptions::default(), &out).is_err());
    }

    #[test]
    fn clipping_splits_paths_at_the_border() {
        let b = Bounds {
            min: [0.0, 0.0],
            max: [1.0, 1.0],
        };
        let path = [(0.1, 0.1), (0.5, 0.5), (1.5, 0.5), (0.5, 0.6), (0.4, 0.6)];
        let runs = clip_runs(path.into_iter(), &b);
        assert_eq!(
            runs,
            vec![vec![(0.1, 0.1), (0.5, 0.5)], vec![(0.5, 0.6), (0.4, 0.6)]]
        );
        let a = fit_aspect(&b, 200.0, 100.0);
        assert!((a.width() / a.height() - 2.0).abs() < 1e-12 && a.contains([0.0, 0.0]));
    }
}
