//! `shared-intent monitor`: a live view of a running pipeline in the terminal. Subscribes to
//! `PREFIX/intent`, `PREFIX/command` and `PREFIX/goals` (read-only: the pipeline does not
//! notice it) and redraws a frame a few times a second until Ctrl-C.

use ipc_types::DEFAULT_PREFIX;

use crate::runtime::StopToken;
use crate::services::launch;
use crate::services::monitor::{MonitorOptions, MonitorStage};

/// Arguments of `shared-intent monitor`.
#[derive(Debug, clap::Args)]
pub struct MonitorArgs {
    /// Service-name prefix of the pipeline to watch.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Redraws per second.
    #[arg(long, default_value_t = 5.0)]
    pub refresh: f64,
    /// Print one frame as soon as a command and an intent from a full window over the goal
    /// set have arrived, then exit (fails if none arrive within --duration, default 10 s).
    #[arg(long)]
    pub once: bool,
    /// Stop after this many seconds (printing the last frame).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Width of the frame in columns [default: $COLUMNS or 100].
    #[arg(long)]
    pub width: Option<usize>,
}

pub fn run(args: MonitorArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.refresh.is_finite() && args.refresh > 0.0 && args.refresh <= 100.0,
        "--refresh must be in (0, 100] redraws per second, got {}",
        args.refresh
    );
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    let width = args
        .width
        .or_else(|| std::env::var("COLUMNS").ok().and_then(|c| c.parse().ok()))
        .unwrap_or(100);
    let stop = StopToken::on_signals()?;
    let mut stage = MonitorStage::new(MonitorOptions {
        prefix: args.prefix.clone(),
        refresh_hz: args.refresh,
        once: args.once,
        duration_s: args.duration,
        width,
    });
    launch::tool_on_iceoryx(&args.prefix, &mut stage, &stop)?;
    Ok(())
}
