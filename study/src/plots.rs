//! Figures in the manner of the paper's: accuracy per method (Fig. 5), lag after a change of
//! goal (Fig. 6), and per trajectory the scene beside each goal's probability over time for
//! every method (Fig. 7, 8). PNG via plotters, with the bundled DejaVu Sans (no system fonts).

use std::path::Path;

use plotters::prelude::*;

use super::data::{GoalSet, Trajectory};
use super::evaluate::Evaluation;
use super::EvalError;
use crate::plot::{color, ensure_font, FONT};

/// Per-trajectory figures beyond this many are skipped (and said so), to keep runs bounded.
pub const MAX_TRAJECTORY_PLOTS: usize = 100;

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> EvalError + '_ {
    move |e| EvalError::Other(format!("{}: drawing failed: {e}", path.display()))
}

/// Writes accuracy.png, lag.png and one traj-<id>.png per trajectory (posteriors must have
/// been kept: `EvalOptions::keep_series`). Returns the files written.
pub fn write_all(
    dir: &Path,
    goals: &GoalSet,
    trajectories: &[Trajectory],
    e: &Evaluation,
) -> Result<Vec<std::path::PathBuf>, EvalError> {
    ensure_font().map_err(|e| EvalError::Other(e.to_string()))?;
    std::fs::create_dir_all(dir).map_err(|source| EvalError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut written = Vec::new();
    let p = dir.join("accuracy.png");
    accuracy(&p, trajectories, e)?;
    written.push(p);
    let p = dir.join("lag.png");
    lag(&p, e)?;
    written.push(p);
    for (i, tr) in trajectories.iter().enumerate() {
        if i >= MAX_TRAJECTORY_PLOTS {
            eprintln!(
                "note: plotted the first {MAX_TRAJECTORY_PLOTS} of {} trajectories",
                trajectories.len()
            );
            break;
        }
        let safe: String = tr
            .id
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        let p = dir.join(format!("traj-{safe}.png"));
        trajectory(&p, goals, tr, i, e)?;
        written.push(p);
    }
    Ok(written)
}

/// Accuracy of a method over a subset of trajectories (by index).
fn accuracy_over(e: &Evaluation, m: usize, pick: &dyn Fn(usize) -> bool) -> Option<f64> {
    let r = &e.methods[m];
    let (s, c) = r
        .trajectories
        .iter()
        .enumerate()
        .filter(|(i, _)| pick(*i))
        .fold((0, 0), |(s, c), (_, t)| (s + t.scored, c + t.correct));
    (s > 0).then(|| c as f64 / s as f64)
}

fn accuracy(path: &Path, trajectories: &[Trajectory], e: &Evaluation) -> Result<(), EvalError> {
    let err = plot_err(path);
    let changed = |i: usize| trajectories.get(i).is_some_and(|t| !t.changes().is_empty());
    type Pick<'a> = Box<dyn Fn(usize) -> bool + 'a>;
    let groups: Vec<(&str, Pick)> = vec![
        ("all", Box::new(|_| true)),
        ("no change of goal", Box::new(move |i| !changed(i))),
        ("change of goal", Box::new(changed)),
    ];
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let nm = e.methods.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption("Percentage of correct predictions", (FONT, 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..groups.len() as f64, 0.0..100.0)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(groups.len() * 2 + 1)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            if (x - k as f64 - 0.5).abs() < 0.01 {
                groups.get(k).map_or(String::new(), |g| g.0.to_string())
            } else {
                String::new()
            }
        })
        .y_desc("% of samples (from the N-th on)")
        .label_style((FONT, 14))
        .draw()
        .map_err(&err)?;
    let width = 0.8 / nm as f64;
    for (m, r) in e.methods.iter().enumerate() {
        let bars: Vec<Rectangle<(f64, f64)>> = groups
            .iter()
            .enumerate()
            .filter_map(|(k, (_, pick))| {
                let acc = accuracy_over(e, m, pick.as_ref())?;
                let x0 = k as f64 + 0.1 + m as f64 * width;
                Some(Rectangle::new(
                    [(x0, 0.0), (x0 + width * 0.9, acc * 100.0)],
                    color(m).filled(),
                ))
            })
            .collect();
        chart
            .draw_series(bars)
            .map_err(&err)?
            .label(r.method.to_string())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], color(m).filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .draw()
        .map_err(&err)?;
    root.present().map_err(&err)?;
    Ok(())
}

fn lag(path: &Path, e: &Evaluation) -> Result<(), EvalError> {
    let err = plot_err(path);
    let root = BitMapBackend::new(path, (900, 500)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let top = e
        .methods
        .iter()
        .flat_map(|r| [r.lag.max.map(|m| m as f64), r.lag.mean_censored])
        .flatten()
        .fold(10.0, f64::max)
        * 1.15;
    let n = e.methods.len().max(1);
    let mut chart = ChartBuilder::on(&root)
        .caption("Lag after a change of goal", (FONT, 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..n as f64, 0.0..top)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 2 + 1)
        .x_label_formatter(&|x| {
            let k = x.floor() as usize;
            if (x - k as f64 - 0.5).abs() < 0.01 {
                e.methods.get(k).map_or(String::new(), |r| {
                    format!("{} (never {}/{})", r.method, r.lag.never, r.lag.changes)
                })
            } else {
                String::new()
            }
        })
        .y_desc("steps (bar: mean, never-followed = steps left; line: median-max followed)")
        .label_style((FONT, 14))
        .draw()
        .map_err(&err)?;
    for (m, r) in e.methods.iter().enumerate() {
        let x = m as f64;
        if let Some(mean) = r.lag.mean_censored.or(r.lag.mean) {
            chart
                .draw_series([Rectangle::new(
                    [(x + 0.2, 0.0), (x + 0.8, mean)],
                    color(m).filled(),
                )])
                .map_err(&err)?;
        }
        if let (Some(med), Some(max)) = (r.lag.median, r.lag.max) {
            chart
                .draw_series(LineSeries::new(
                    [(x + 0.5, med), (x + 0.5, max as f64)],
                    BLACK.stroke_width(2),
                ))
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}

fn trajectory(
    path: &Path,
    goals: &GoalSet,
    tr: &Trajectory,
    index: usize,
    e: &Evaluation,
) -> Result<(), EvalError> {
    let err = plot_err(path);
    let rows = e.methods.len().max(1);
    let root = BitMapBackend::new(path, (1200, 260 * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let root = root
        .titled(&format!("trajectory {}", tr.id), (FONT, 20))
        .map_err(&err)?;
    let (scene, probs) = root.split_horizontally(500);

    // The scene, seen from above (x, y).
    let pts: Vec<(f64, f64)> = tr
        .positions
        .iter()
        .chain(goals.goals.iter().map(|g| &g.position))
        .map(|p| (p.x, p.y))
        .collect();
    let (mut x0, mut x1, mut y0, mut y1) = pts.iter().fold(
        (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ),
        |(a, b, c, d), &(x, y)| (a.min(x), b.max(x), c.min(y), d.max(y)),
    );
    let span = (x1 - x0).max(y1 - y0).max(1e-9) * 0.55;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    (x0, x1, y0, y1) = (cx - span, cx + span, cy - span, cy + span);
    let mut chart = ChartBuilder::on(&scene)
        .margin(15)
        .x_label_area_size(35)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(&err)?;
    chart
        .configure_mesh()
        .x_desc("x")
        .y_desc("y")
        .label_style((FONT, 13))
        .draw()
        .map_err(&err)?;
    chart
        .draw_series(LineSeries::new(
            tr.positions.iter().map(|p| (p.x, p.y)),
            BLACK.stroke_width(2),
        ))
        .map_err(&err)?;
    if let Some(p) = tr.positions.first() {
        chart
            .draw_series([Circle::new((p.x, p.y), 5, BLACK.filled())])
            .map_err(&err)?;
    }
    for &c in &tr.changes() {
        let p = tr.positions[c];
        chart
            .draw_series([Cross::new((p.x, p.y), 7, RED.stroke_width(2))])
            .map_err(&err)?;
    }
    for (g, goal) in goals.goals.iter().enumerate() {
        let p = (goal.position.x, goal.position.y);
        chart
            .draw_series([EmptyElement::at(p)
                + Circle::new((0, 0), 9, color(g).filled())
                + Text::new(goal.id.clone(), (12, -6), (FONT, 15).into_font())])
            .map_err(&err)?;
    }

    // P(G) over time, one panel per method.
    let panels = probs.split_evenly((rows, 1));
    for (m, (r, area)) in e.methods.iter().zip(panels.iter()).enumerate() {
        let Some(score) = r.trajectories.get(index) else {
            continue;
        };
        let steps = score.probabilities.len().max(2);
        let mut c = ChartBuilder::on(area)
            .caption(format!("{}: P(G) per motion step", r.method), (FONT, 15))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d(0..steps, 0.0..1.02)
            .map_err(&err)?;
        c.configure_mesh()
            .label_style((FONT, 12))
            .draw()
            .map_err(&err)?;
        for g in 0..goals.goals.len() {
            c.draw_series(LineSeries::new(
                score
                    .probabilities
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (i, p[g])),
                color(g).stroke_width(2),
            ))
            .map_err(&err)?
            .label(goals.goals[g].id.clone())
            .legend(move |(x, y)| {
                PathElement::new([(x, y), (x + 14, y)], color(g).stroke_width(2))
            });
        }
        for &ch in &tr.changes() {
            c.draw_series(LineSeries::new([(ch, 0.0), (ch, 1.02)], RED.mix(0.6)))
                .map_err(&err)?;
        }
        c.draw_series(LineSeries::new(
            [(e.window - 1, 0.0), (e.window - 1, 1.02)],
            BLACK.mix(0.3),
        ))
        .map_err(&err)?;
        if m == 0 {
            c.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((FONT, 12))
                .draw()
                .map_err(&err)?;
        }
    }
    root.present().map_err(&err)?;
    Ok(())
}
