//! `shared-intent log --mcap FILE`: records the pipeline's goals, hand poses, intents and
//! commands as ROS 2 messages in MCAP (what rosbag2 writes), for Foxglove, `ros2 bag` and
//! `learn --demos FILE.mcap`.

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
    let stop = crate::runtime::StopToken::on_signals()?;
    let mut stage = crate::ros2::mcap::McapLog::create(crate::ros2::mcap::LogOptions {
        out: args.mcap.clone(),
        namespace: args.namespace,
        frame_id: args.frame_id,
        duration_s: args.duration,
    })?;
    let report = crate::services::launch::tool_on_iceoryx(&args.prefix, &mut stage, &stop)
        .with_context(|| format!("recording {}", args.mcap.display()))?;
    eprintln!(
        "wrote {} messages ({} hand poses) to {}",
        report.sent,
        report.received,
        args.mcap.display()
    );
    Ok(())
}

#[cfg(not(feature = "ros2"))]
pub fn run(_args: LogArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without ROS 2 support: rebuild with `cargo build --release --features ros2`"
    )
}
