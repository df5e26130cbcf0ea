//! `shared-intent log --mcap FILE`: records the pipeline's goals, hand poses, intents and
//! commands as ROS 2 messages in MCAP (what rosbag2 writes), for Foxglove, `ros2 bag` and
//! `learn --demos FILE.mcap`. Needs the `ros2` feature (the MCAP writer and the ROS types);
//! built with `view` too, the file also carries the live view's Foxglove channels, drawn
//! by the same code, so a recording opens in Foxglove as the live view shows the run.

use std::path::PathBuf;

use ipc_types::DEFAULT_PREFIX;

/// Arguments of `shared-intent log`.
#[derive(Debug, clap::Args)]
pub struct LogArgs {
    /// The MCAP file to write.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: PathBuf,
    /// Service-name prefix of the pipeline to record.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Record for this long, s [default: until Ctrl-C].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// ROS namespace of the recorded topics.
    #[arg(long, default_value = "/shared_intent")]
    pub namespace: String,
    /// frame_id of the recorded messages.
    #[arg(long, default_value = "world")]
    pub frame_id: String,
    /// Frames per second of the Foxglove `/scene` and `/intent` channels (feature `view`),
    /// in the pipeline's time.
    #[arg(long = "view-rate", value_name = "HZ", default_value_t = 30.0)]
    pub view_rate: f64,
    /// Seconds of the hand's and the robot's path drawn on `/scene`.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub path_seconds: f64,
    /// Record the ROS 2 channels only, not the Foxglove ones.
    #[arg(long)]
    pub no_foxglove: bool,
    #[command(flatten)]
    pub picture: super::view::PictureArgs,
}

#[cfg(feature = "ros2")]
pub fn run(args: LogArgs) -> anyhow::Result<()> {
    use anyhow::Context;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    #[cfg(feature = "view")]
    let foxglove = foxglove_options(&args)?;
    #[cfg(not(feature = "view"))]
    anyhow::ensure!(
        !args.picture.any(),
        "--model, --speed-limit, --command-timeout-ms, --arm-centre and --arm-yaw draw the \
         Foxglove channels, which this binary was built without: rebuild with `cargo build \
         --release --features ros2,view`"
    );
    let stop = crate::runtime::StopToken::on_signals()?;
    let mut stage = crate::ros2::mcap::McapLog::create(crate::ros2::mcap::LogOptions {
        out: args.mcap.clone(),
        namespace: args.namespace,
        frame_id: args.frame_id,
        duration_s: args.duration,
        #[cfg(feature = "view")]
        foxglove,
    })?;
    let report = crate::services::launch::tool_on_iceoryx(&args.prefix, &mut stage, &stop)
        .with_context(|| format!("recording {}", args.mcap.display()))?;
    let written = report
        .figures::<crate::ros2::mcap::LogFigures>()
        .context("the log's report")?
        .messages_written;
    eprintln!(
        "wrote {written} messages ({} hand poses) to {}",
        report.received,
        args.mcap.display()
    );
    Ok(())
}

/// The Foxglove channels' settings, checked (`None` with --no-foxglove).
#[cfg(all(feature = "ros2", feature = "view"))]
fn foxglove_options(
    args: &LogArgs,
) -> anyhow::Result<Option<crate::ros2::mcap_foxglove::FoxgloveOptions>> {
    use crate::services::view::painter::PainterOptions;
    if args.no_foxglove {
        return Ok(None);
    }
    anyhow::ensure!(
        args.view_rate.is_finite() && args.view_rate > 0.0 && args.view_rate <= 240.0,
        "--view-rate must be in (0, 240] frames per second, got {}",
        args.view_rate
    );
    anyhow::ensure!(
        args.path_seconds.is_finite() && args.path_seconds >= 0.0 && args.path_seconds <= 600.0,
        "--path-seconds must be in [0, 600], got {}",
        args.path_seconds
    );
    let picture = args.picture.resolve()?;
    Ok(Some(crate::ros2::mcap_foxglove::FoxgloveOptions {
        painter: PainterOptions {
            prefix: args.prefix.clone(),
            rate_hz: args.view_rate,
            path_seconds: args.path_seconds,
            field: Some(picture.field),
            arm: picture.arm,
            obstacles: picture.obstacles,
        },
        command_timeout_ms: picture.command_timeout_ms,
    }))
}

#[cfg(not(feature = "ros2"))]
pub fn run(_args: LogArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without ROS 2 support: rebuild with `cargo build --release --features ros2`"
    )
}
