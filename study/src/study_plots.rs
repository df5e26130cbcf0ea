//! The study's figures: per scene, the robot paths of the first trials under each condition
//! (top view, x-y), and the metrics as bars with their 95 % intervals, one panel per metric.
//! PNG via plotters with the embedded font, like the evaluation's figures.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::study::{ConditionReport, Interval, SceneReport, StudyReport};
use super::EvalError;
use crate::plot::{color, ensure_font, FONT};

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Other(format!("{}: drawing failed: {e}", path.display()))
}

/// Writes paths-PROFILE-SCENE.png and metrics-PROFILE-SCENE.png per profile and scene into `dir` (created if missing).
pub fn write_study_plots(dir: &Path, report: &StudyReport) -> Result<Vec<PathBuf>, EvalError> {
    ensure_font().map_err(|e| EvalError::Other(e.to_string()))?;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    for profile in &report.profiles {
        for s in &profile.scenes {
            let p = dir.join(format!("paths-{}-{}.png", profile.name, s.name));
            paths(&p, s)?;
            written.push(p);
            let p = dir.join(format!("metrics-{}-{}.png", profile.name, s.name));
            metrics(&p, s)?;
            written.push(p);
        }
    }
    Ok(written)
}

fn paths(path: &Path, s: &SceneReport) -> Result<(), EvalError> {
    let err = plot_err(path);
    let n = s.conditions.len().max(1);
    let root = BitMapBackend::new(path, (320 * n as u32, 380)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (lo, hi) = bounds(s);
    for ((c, r), area) in s.conditions.iter().zip(root.split_evenly((1, n))) {
        let mut chart = ChartBuilder::on(&area)
            .caption(format!("{}: {}", s.name, c.as_str()), (FONT, 16))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d(lo.0..hi.0, lo.1..hi.1)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FONT, 11))
            .draw()
            .map_err(&err)?;
        for (i, p) in r.paths.iter().enumerate() {
            chart
                .draw_series(LineSeries::new(
                    p.iter().map(|q| (q.x, q.y)),
                    color(i).mix(0.8).stroke_width(1),
                ))
                .map_err(&err)?;
        }
        chart
            .draw_series(
                s.goals
                    .iter()
                    .map(|g| Circle::new((g.x, g.y), 6, BLACK.stroke_width(2))),
            )
            .map_err(&err)?;
        chart
            .draw_series(
                s.targets
                    .iter()
                    .take(r.paths.len())
                    .enumerate()
                    .map(|(i, t)| Cross::new((t.x, t.y), 5, color(i).stroke_width(2))),
            )
            .map_err(&err)?;
    }
    root.present().map_err(&err)?;
    Ok(())
}

/// A square view around the goals, targets and kept paths.
fn bounds(s: &SceneReport) -> ((f64, f64), (f64, f64)) {
    let pts = s
        .goals
        .iter()
        .chain(&s.targets)
        .chain(
            s.conditions
                .iter()
                .flat_map(|(_, r)| r.paths.iter().flatten()),
        )
        .filter(|p| p.is_finite());
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pts {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    if x0 > x1 {
        return ((-0.5, -0.7), (0.5, 0.3));
    }
    let side = (x1 - x0).max(y1 - y0).max(0.1) * 1.1;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (
        (cx - side / 2.0, cy - side / 2.0),
        (cx + side / 2.0, cy + side / 2.0),
    )
}

type Metric = (&'static str, fn(&ConditionReport) -> Interval);

const METRICS: [Metric; 7] = [
    ("success rate", |r| r.success_rate),
    ("time to goal (s)", |r| r.time_to_goal_s),
    ("path length (m)", |r| r.path_m),
    ("effort ∫|u|dt (m)", |r| r.effort_m),
    ("submovements", |r| r.submovements),
    ("disagreement (rad)", |r| r.disagreement_rad),
    ("wrong-goal rate", |r| r.wrong_goal_rate),
];

fn metrics(path: &Path, s: &SceneReport) -> Result<(), EvalError> {
    let err = plot_err(path);
    let root = BitMapBackend::new(path, (1200, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let n = s.conditions.len();
    for ((title, get), area) in METRICS.iter().zip(root.split_evenly((2, 3))) {
        let top = s
            .conditions
            .iter()
            .map(|(_, r)| get(r))
            .flat_map(|i| [i.mean, i.hi])
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            .max(1e-3)
            * 1.1;
        let mut chart = ChartBuilder::on(&area)
            .caption(format!("{}: {title}", s.name), (FONT, 16))
            .margin(10)
            .x_label_area_size(28)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..n as f64, 0.0..top)
            .map_err(&err)?;
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 0.01 {
                    s.conditions
                        .get(k)
                        .map_or(String::new(), |c| c.0.as_str().to_string())
                } else {
                    String::new()
                }
            })
            .label_style((FONT, 11))
            .draw()
            .map_err(&err)?;
        for (k, (_, r)) in s.conditions.iter().enumerate() {
            let i = get(r);
            if !i.mean.is_finite() {
                continue;
            }
            let x = k as f64;
            chart
                .draw_series([Rectangle::new(
                    [(x + 0.2, 0.0), (x + 0.8, i.mean)],
                    color(k).filled(),
                )])
                .map_err(&err)?;
            chart
                .draw_series(LineSeries::new(
                    [(x + 0.5, i.lo.max(0.0)), (x + 0.5, i.hi)],
                    BLACK.stroke_width(2),
                ))
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}
