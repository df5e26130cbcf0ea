//! `shared-intent-inject`: the fault injector, acting as a foreign device or rogue process
//! on a running pipeline (see docs/troubleshooting.md, "Bad input and fault injection"). A test tool, so it
//! lives beside the product, not in it.

use anyhow::{bail, Context};
use clap::Parser;
use ipc_types::DEFAULT_PREFIX;
use shared_intent::runtime::StopToken;
use shared_intent::services::PipelineConfig;
use shared_intent_testkit::inject::{self, Case, InjectOptions, CASES};

/// A valid stream with bad messages of one kind mixed in (`--list` shows the cases).
#[derive(Debug, Parser)]
#[command(name = "shared-intent-inject", version, about)]
pub struct InjectArgs {
    /// Service-name prefix of the pipeline to feed.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// What to mix into the stream (`--list` shows the cases).
    #[arg(long, required_unless_present = "list")]
    pub case: Option<String>,
    /// Pose rate, Hz.
    #[arg(long, value_name = "HZ", default_value_t = 200.0)]
    pub rate: f64,
    /// How long to publish, s.
    #[arg(long, value_name = "S", default_value_t = 1.5)]
    pub duration: f64,
    /// One bad message (or fault) per this many poses.
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub every: u64,
    /// Wait at most this long for infer, blend and actuate to be listening (0: do not wait), s.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub wait: f64,
    /// Print the cases, one per line, and exit.
    #[arg(long)]
    pub list: bool,
}

fn main() -> anyhow::Result<()> {
    let args = InjectArgs::parse();
    if args.list {
        for (_, name, what) in CASES {
            println!("{name:<18} {what}");
        }
        return Ok(());
    }
    let Some(name) = &args.case else {
        bail!("--case is required (see --list)");
    };
    let case = Case::parse(name).context("--case")?;
    if !(args.rate.is_finite() && args.rate > 0.0 && args.rate <= 100_000.0) {
        bail!("--rate must be in (0, 100000] Hz, got {}", args.rate);
    }
    if !(args.duration.is_finite() && args.duration > 0.0) {
        bail!("--duration must be positive, got {}", args.duration);
    }
    if args.every == 0 {
        bail!("--every must be at least 1");
    }
    if !(args.wait.is_finite() && args.wait >= 0.0) {
        bail!("--wait must be zero or positive, got {}", args.wait);
    }
    let stop = StopToken::on_signals()?;
    let summary = inject::run(
        &InjectOptions {
            prefix: args.prefix.clone(),
            case,
            rate_hz: args.rate,
            duration_s: args.duration,
            every: args.every,
            wait_s: args.wait,
            queue_depth: PipelineConfig::default().queue_depth,
        },
        &stop,
    )?;
    println!(
        "{}",
        serde_json::to_string(&summary).context("serialising the summary")?
    );
    Ok(())
}
