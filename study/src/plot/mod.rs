//! Pictures (PNG, plotters): the learned vector field with demonstrations and rollouts
//! (paper Fig. 3b-c), and latency percentile curves of a pipeline run.
//!
//! Text is drawn with DejaVu Sans embedded in the binary, so plots look the same on a
//! machine without system fonts (a robot PC, a CI container).

pub mod field;
pub mod latency;
pub mod latency_input;
pub mod model;

use std::path::PathBuf;
use std::sync::OnceLock;

use plotters::style::{FontStyle, RGBColor};

/// The family name plots use; registered to the embedded font.
pub const FONT: &str = "sans-serif";

/// The categorical colours of every figure (matplotlib's tab10), so that a method or a goal
/// has the same colour in all the pictures of a run.
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The i-th categorical colour, cycling.
pub fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// Everything that can go wrong making a picture.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("the embedded font could not be loaded")]
    Font,
    #[error("{path}: drawing failed: {reason}")]
    Draw { path: PathBuf, reason: String },
    #[error("{path}: {reason}")]
    Input { path: PathBuf, reason: String },
    #[error("{path}: line {line}: {reason}")]
    InputLine {
        path: PathBuf,
        line: usize,
        reason: String,
    },
    #[error("nothing to plot: {0}")]
    Empty(String),
}

/// Registers the embedded font once per process.
pub fn ensure_font() -> Result<(), PlotError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        [FontStyle::Normal, FontStyle::Bold, FontStyle::Italic]
            .into_iter()
            .all(|s| plotters::style::register_font(FONT, s, FONT_BYTES).is_ok())
    });
    ok.then_some(()).ok_or(PlotError::Font)
}

pub(crate) fn draw_err(path: &std::path::Path) -> impl Fn(String) -> PlotError + '_ {
    move |reason| PlotError::Draw {
        path: path.to_path_buf(),
        reason,
    }
}
