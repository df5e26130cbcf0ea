//! `shared-intent ros2`: the ROS 2 bridge as a service of the pipeline `--prefix`.

use super::pipeline_args::ServiceArgs;
use crate::services::PipelineConfig;

/// The bridge's own flags; each overrides the config's `[ros2]` section.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct Ros2Flags {
    /// DDS domain (as ROS_DOMAIN_ID) [default: 0].
    #[arg(long, value_name = "ID")]
    pub domain_id: Option<u16>,
    /// Namespace of the bridge's topics [default: /shared_intent].
    #[arg(long, value_name = "NS")]
    pub namespace: Option<String>,
    /// DDS over loopback only (as ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST).
    #[arg(long)]
    pub localhost_only: bool,
    /// Frame of every position in and out [default: world].
    #[arg(long, value_name = "FRAME")]
    pub frame_id: Option<String>,
    /// Also read TwistStamped on this topic into a virtual hand [default: off].
    #[arg(long, value_name = "TOPIC")]
    pub hand_twist: Option<String>,
}

impl Ros2Flags {
    /// Applies the flags to `cfg.ros2` and validates the result.
    pub fn apply(&self, cfg: &mut PipelineConfig) -> anyhow::Result<()> {
        let r = &mut cfg.ros2;
        if let Some(d) = self.domain_id {
            r.domain_id = d;
        }
        if let Some(n) = &self.namespace {
            r.namespace = n.clone();
        }
        if self.localhost_only {
            r.localhost_only = true;
        }
        if let Some(f) = &self.frame_id {
            r.frame_id = f.clone();
        }
        if let Some(t) = &self.hand_twist {
            r.hand_twist_topic = t.clone();
        }
        cfg.validate()?;
        Ok(())
    }
}

/// Arguments of `shared-intent ros2`.
#[derive(Debug, clap::Args)]
pub struct Ros2Args {
    #[command(flatten)]
    pub service: ServiceArgs,
    #[command(flatten)]
    pub ros2: Ros2Flags,
}

#[cfg(feature = "ros2")]
pub fn run(args: Ros2Args) -> anyhow::Result<()> {
    let stop = crate::runtime::StopToken::on_signals()?;
    let mut cfg = args.service.pipeline.load()?;
    args.ros2.apply(&mut cfg)?;
    let report = crate::ros2::run(&cfg, &stop)?;
    args.service.finish(&report)
}

#[cfg(not(feature = "ros2"))]
pub fn run(_args: Ros2Args) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the ROS 2 bridge: rebuild with `cargo build --release --features ros2`"
    )
}
