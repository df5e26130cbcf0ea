//! `shared-intent ros2`: the ROS 2 bridge as a service of the pipeline `--prefix`.

use super::pipeline_args::{Ros2Flags, ServiceArgs};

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
    cfg: &shared_intent_ros2::Ros2Config,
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
