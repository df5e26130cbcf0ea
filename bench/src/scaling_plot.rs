//! The scaling figures: per-step cost of SDD and SPD (median, with the p90 as a dashed line)
//! against one parameter, as a PNG drawn with the project's font and palette.

use std::path::Path;

use anyhow::{anyhow, Context};
use plotters::prelude::*;
use shared_intent::plot::{color, ensure_font, FONT};

/// One curve: (x, median µs, p90 µs) per point.
pub struct Curve<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64, f64)>,
}

/// Draws `curves` against `x_desc` to `out` (linear axes, so linear growth is a straight line).
pub fn plot_scaling(title: &str, x_desc: &str, curves: &[Curve], out: &Path) -> anyhow::Result<()> {
    ensure_font().map_err(|e| anyhow!("{e}"))?;
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let pts = || curves.iter().flat_map(|c| c.points.iter());
    let x_hi = pts().map(|p| p.0).fold(1.0, f64::max) * 1.05;
    let y_hi = pts().map(|p| p.2.max(p.1)).fold(1.0, f64::max) * 1.1;
    let e = |e: String| anyhow!("{}: drawing failed: {e}", out.display());
    let root = BitMapBackend::new(out, (900, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 20))
        .margin(16)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(0.0..x_hi, 0.0..y_hi)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("CPU time per step (µs)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (i, c) in curves.iter().enumerate() {
        let col = color(i);
        chart
            .draw_series(LineSeries::new(
                c.points.iter().map(|p| (p.0, p.1)),
                col.stroke_width(2),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{} median", c.label))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(2)));
        chart
            .draw_series(
                c.points
                    .iter()
                    .map(|p| Circle::new((p.0, p.1), 4, col.filled())),
            )
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(DashedLineSeries::new(
                c.points.iter().map(|p| (p.0, p.2)),
                6,
                4,
                col.stroke_width(1),
            ))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{} p90", c.label))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(1)));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font((FONT, 14))
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}
