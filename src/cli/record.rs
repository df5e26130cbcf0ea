//! `shared-intent record`: demonstrations from a live device. Subscribes to
//! `PREFIX/hand_pose`, cuts the stream into one demonstration per approach
//! ([`crate::workflow::segment`]) and writes the CSV `learn` reads. The file is rewritten
//! (atomically) after every finished demonstration, so a crash loses at most the approach in
//! progress; Ctrl-C ends the recording cleanly.

use std::path::PathBuf;

use ipc_types::DEFAULT_PREFIX;

use crate::runtime::StopToken;
use crate::services::launch;
use crate::services::record::{RecordOptions, RecordStage};
use crate::workflow::segment::{SegmentMode, SegmentOptions};

/// Arguments of `shared-intent record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Where to write the demonstrations (CSV `demo,t,x,y[,z],vx,vy[,vz]`, metres).
    #[arg(long)]
    pub out: PathBuf,
    /// Service-name prefix of the pipeline whose hand poses to record.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// How approaches are delimited: `rest` (the hand comes to rest at the goal) or
    /// `button` (a device button is held while demonstrating).
    #[arg(long, value_enum, default_value_t = Segmentation::Rest)]
    pub segment: Segmentation,
    /// The button bit of `HandPose.buttons` (with `--segment button`).
    #[arg(long, default_value_t = 0)]
    pub button_bit: u32,
    /// The hand is at rest when it stays within this radius (m) ...
    #[arg(long, default_value_t = 0.01)]
    pub rest_radius: f64,
    /// ... for this long (s).
    #[arg(long, default_value_t = 0.2)]
    pub rest_time: f64,
    /// A sample slower than this (m/s) is a stop (a rest, or where an approach begins).
    #[arg(long, default_value_t = 0.02)]
    pub rest_speed: f64,
    /// Shorter demonstrations (samples) are discarded.
    #[arg(long, default_value_t = 10)]
    pub min_samples: usize,
    /// Demonstrations with a shorter path (m) are discarded.
    #[arg(long, default_value_t = 0.05)]
    pub min_length: f64,
    /// Keep only approaches that end within this distance (m) of a goal of the pipeline's
    /// goal set (`PREFIX/goals`), so returns between approaches are not recorded; without a
    /// goal set every approach is kept.
    #[arg(long, default_value_t = 0.05)]
    pub goal_radius: f64,
    /// Keep approaches wherever they end (ignore the goal set).
    #[arg(long)]
    pub any_end: bool,
    /// Dimension of the written demonstrations: 3, or 2 to keep x and y only.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dim: u8,
    /// Stop after this many demonstrations.
    #[arg(long)]
    pub demos: Option<usize>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Segmentation {
    Rest,
    Button,
}

pub fn run(args: RecordArgs) -> anyhow::Result<()> {
    let mode = match args.segment {
        Segmentation::Rest => SegmentMode::Rest {
            radius: args.rest_radius,
            dwell_s: args.rest_time,
            speed: args.rest_speed,
        },
        Segmentation::Button => SegmentMode::Button {
            bit: args.button_bit,
        },
    };
    let opts = SegmentOptions {
        mode,
        min_samples: args.min_samples,
        min_length: args.min_length,
        ..SegmentOptions::default()
    };
    opts.validate()
        .map_err(|e| anyhow::anyhow!("invalid option: {e}"))?;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    anyhow::ensure!(args.demos != Some(0), "--demos must be at least 1");
    anyhow::ensure!(
        args.goal_radius.is_finite() && args.goal_radius > 0.0,
        "--goal-radius must be positive, got {}",
        args.goal_radius
    );
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        anyhow::ensure!(
            dir.is_dir(),
            "the directory of --out, {}, does not exist",
            dir.display()
        );
    }

    let stop = StopToken::on_signals()?;
    let mut stage = RecordStage::new(RecordOptions {
        out: args.out.clone(),
        prefix: args.prefix.clone(),
        mode,
        segment: opts,
        goal_radius: args.goal_radius,
        any_end: args.any_end,
        dim: usize::from(args.dim),
        demos: args.demos,
        duration_s: args.duration,
    });
    launch::tool_on_iceoryx(&args.prefix, &mut stage, &stop)?;
    Ok(())
}
