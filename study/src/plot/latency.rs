//! `plot latency`: latency against percentile for each stage, on HdrHistogram's usual axes
//! (x = 1/(1 − q) on a log scale, so the tail gets room; y log µs). A stage's maximum is
//! marked past its last percentile, its budget (when the report has one) as a cross.

use std::path::Path;

use plotters::prelude::*;

use super::latency_input::{LatencySource, StageCurve};
use super::{color, draw_err, ensure_font, PlotError, FONT};

/// x coordinate of quantile q: log10(1/(1 − q)), 50 % at 0.3, 99 % at 2, 99.9 % at 3.
fn x_of(q: f64) -> f64 {
    -(1.0 - q.min(1.0 - 1e-9)).log10()
}

fn x_label(x: f64) -> String {
    if (x - x.round()).abs() > 0.02 {
        return String::new();
    }
    let nines = x.round() as usize;
    let pct = 100.0 * (1.0 - 10f64.powf(-x.round()));
    let digits = nines.saturating_sub(2);
    format!("{pct:.digits$}%")
}

/// Draws the curves to a PNG at `out`.
pub fn plot_latency(
    curves: &[StageCurve],
    source: LatencySource,
    title: &str,
    out: &Path,
) -> Result<(), PlotError> {
    ensure_font()?;
    if curves.is_empty() {
        return Err(PlotError::Empty("no stages".into()));
    }
    let err = draw_err(out);
    // The x position of each stage's maximum: its quantile 1 − 1/count when the count is
    // known, else half a decade past its last percentile.
    let max_x = |c: &StageCurve| {
        let last = c.points.last().map_or(0.0, |p| x_of(p.0));
        match c.count {
            Some(n) if n > 1 => x_of(1.0 - 1.0 / n as f64).max(last + 0.2),
            _ => last + 0.5,
        }
    };
    let x_hi = curves
        .iter()
        .map(|c| max_x(c).max(c.budget.map_or(0.0, |b| x_of(b.0 / 100.0))))
        .fold(3.0, f64::max)
        .ceil()
        + 0.25;
    let values = curves.iter().flat_map(|c| {
        c.points
            .iter()
            .map(|p| p.1)
            .chain(c.max)
            .chain(c.budget.map(|b| b.1))
    });
    let (lo, hi) = values
        .filter(|v| *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return Err(PlotError::Empty("every latency is zero".into()));
    }
    let (y_lo, y_hi) = (lo / 1.6, hi * 1.6);

    let root = BitMapBackend::new(out, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let sub = match source {
        LatencySource::Report => "from a report: p50, p99, p99.9 and max per stage",
        LatencySource::HdrLog => "from an HdrHistogram interval log: full distributions",
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("{title} — {sub}"), (FONT, 20))
        .margin(16)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_hi, (y_lo..y_hi).log_scale())
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_labels(x_hi.ceil() as usize + 1)
        .x_label_formatter(&|x| x_label(*x))
        .y_desc("latency (µs)")
        .x_desc("percentile")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|e| err(e.to_string()))?;

    // The median has no decade of its own on this axis: mark it.
    let median = x_of(0.5);
    chart
        .draw_series([PathElement::new(
            vec![(median, y_lo), (median, y_hi)],
            RGBColor(160, 160, 160).stroke_width(1),
        )])
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series([Text::new(
            "50%",
            (median + 0.03, y_lo * 1.15),
            (FONT, 13).into_font().color(&RGBColor(110, 110, 110)),
        )])
        .map_err(|e| err(e.to_string()))?;
    for (i, c) in curves.iter().enumerate() {
        let color = color(i);
        let pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .map(|(q, v)| (x_of(*q), v.max(y_lo)))
            .collect();
        let label = match c.count {
            Some(n) => format!("{} (n = {n})", c.name),
            None => c.name.clone(),
        };
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), color.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 22, y)], color.stroke_width(3))
            });
        if c.points.len() <= 8 {
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 4, color.filled())))
                .map_err(|e| err(e.to_string()))?;
        }
        if let (Some(m), Some(last)) = (c.max, pts.last()) {
            let p = (max_x(c), m.max(y_lo));
            chart
                .draw_series([PathElement::new(vec![*last, p], color.stroke_width(1))])
                .map_err(|e| err(e.to_string()))?;
            chart
                .draw_series([TriangleMarker::new(p, 6, color.filled())])
                .map_err(|e| err(e.to_string()))?;
        }
        if let Some((pct, us)) = c.budget {
            let p = (x_of(pct / 100.0), us);
            chart
                .draw_series([Cross::new(p, 7, color.stroke_width(2))])
                .map_err(|e| err(e.to_string()))?;
        }
    }
    // Budget labels, one per distinct budget (stages often share one).
    let mut budgets: Vec<((f64, f64), Vec<&str>)> = Vec::new();
    for c in curves {
        if let Some(b) = c.budget {
            match budgets.iter_mut().find(|(k, _)| *k == b) {
                Some((_, names)) => names.push(&c.name),
                None => budgets.push((b, vec![&c.name])),
            }
        }
    }
    let ink = RGBColor(70, 70, 70);
    for ((pct, us), names) in &budgets {
        chart
            .draw_series([Text::new(
                format!("budget {us} µs @ p{pct}: {}", names.join(", ")),
                (x_of(pct / 100.0) + 0.06, *us),
                (FONT, 12).into_font().color(&ink),
            )])
            .map_err(|e| err(e.to_string()))?;
    }
    chart
        .draw_series([Text::new(
            if budgets.is_empty() {
                "▲ maximum"
            } else {
                "▲ maximum    × budget (value @ percentile)"
            },
            (x_hi * 0.62, y_lo * 1.25),
            (FONT, 13).into_font().color(&ink),
        )])
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(180, 180, 180))
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentile_axis() {
        assert!((x_of(0.99) - 2.0).abs() < 1e-12);
        assert!((x_of(0.999) - 3.0).abs() < 1e-9);
        assert_eq!(x_label(2.0), "99%");
        assert_eq!(x_label(3.0), "99.9%");
        assert_eq!(x_label(1.0), "90%");
        assert_eq!(x_label(x_of(0.5)), "");
        assert_eq!(x_label(0.0), "0%");
        assert_eq!(x_label(1.5), "");
        assert!(x_of(1.0).is_finite());
    }
}
