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
    /// Whether any flag was given (`run` refuses them without `--ros2`).
    pub fn any(&self) -> bool {
        self.domain_id.is_some()
            || self.namespace.is_some()
            || self.localhost_only
            || self.frame_id.is_some()
            || self.hand_twist.is_some()
    }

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
    args.service.finish(&report)?;
    if let Some(note) = nothing_arrived(&cfg.ros2, &report) {
        eprintln!("{note}");
    }
    Ok(())
}

/// What the bridge waited for, when nothing came: a run with no ROS 2 publisher otherwise
/// ends in a table of zeros, which does not say where the poses were expected.
#[cfg(feature = "ros2")]
pub fn nothing_arrived(
    cfg: &crate::ros2::config::Ros2Config,
    bridge: &crate::runtime::report::ServiceReport,
) -> Option<String> {
    if bridge.received > 0 || bridge.invalid > 0 {
        return None;
    }
    let mut inputs = format!(
        "geometry_msgs/PoseStamped on {}",
        cfg.full_name(&cfg.hand_pose_topic)
    );
    if !cfg.hand_twist_topic.is_empty() {
        inputs += &format!(
            " or geometry_msgs/TwistStamped on {}",
            cfg.full_name(&cfg.hand_twist_topic)
        );
    }
    let reach = if cfg.localhost_only {
        "this host only (--localhost-only)"
    } else {
        "the network"
    };
    Some(format!(
        "note: no hand input arrived from ROS 2: the bridge waited for {inputs} (frame {:?}), \
         with goals as geometry_msgs/PoseArray on {}, on DDS domain {} over {reach}; a \
         publisher needs the same ROS_DOMAIN_ID, topic names and discovery range",
        cfg.frame_id,
        cfg.full_name(&cfg.goals_topic),
        cfg.domain_id,
    ))
}

#[cfg(not(feature = "ros2"))]
pub fn run(_args: Ros2Args) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the ROS 2 bridge: rebuild with `cargo build --release --features ros2`"
    )
}

/// `run --ros2`: the pipeline with the bridge as its input device (see `ros2::pipeline`).
#[cfg(feature = "ros2")]
pub fn run_pipeline(
    args: &super::run::RunArgs,
    mut cfg: PipelineConfig,
    stop: &crate::runtime::StopToken,
) -> anyhow::Result<()> {
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    if let Some(m) = &args.method {
        cfg.infer.method = m.clone();
    }
    if let Some(m) = &args.model {
        cfg.infer.model = Some(m.clone());
    }
    args.ros2_flags.apply(&mut cfg)?;
    if args.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    let (bridge, others) = crate::ros2::pipeline::run(&cfg, args.duration, stop)?;
    if args.json {
        let all: Vec<_> = std::iter::once(&bridge).chain(&others).collect();
        println!("{}", serde_json::to_string(&all)?);
    } else {
        for r in std::iter::once(&bridge).chain(&others) {
            eprint!("{}", r.table());
        }
    }
    if let Some(note) = nothing_arrived(&cfg.ros2, &bridge) {
        eprintln!("{note}");
    }
    Ok(())
}

#[cfg(not(feature = "ros2"))]
pub fn run_pipeline(
    _args: &super::run::RunArgs,
    _cfg: PipelineConfig,
    _stop: &crate::runtime::StopToken,
) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the ROS 2 bridge: rebuild with `cargo build --release --features ros2`"
    )
}
