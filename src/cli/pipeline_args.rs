//! Arguments every pipeline service shares (`publish`, `infer`, `blend`, `actuate`, `run`).

use std::path::PathBuf;

use anyhow::Context;

use crate::services::{PipelineConfig, WaitMode};

/// Options common to the pipeline services; each overrides the config file.
#[derive(Debug, Clone, clap::Args)]
pub struct PipelineArgs {
    /// Pipeline configuration (TOML); every field has a default.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Service-name prefix, so that pipelines never collide [default: shared_intent].
    #[arg(long)]
    pub prefix: Option<String>,
    /// Pose rate, Hz [default: 50].
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// How to wait for input [default: auto].
    #[arg(long, value_parser = wait_mode_parser())]
    pub wait: Option<WaitMode>,
    /// Run the services with SCHED_FIFO on this base priority (1-99; needs CAP_SYS_NICE):
    /// each stage above the stages it feeds, up to base + 4 (`[wait] chain_priority`).
    #[arg(long, value_name = "PRIO")]
    pub realtime: Option<u8>,
    /// The robot actuate drives [default: point]: `panda` is the Franka Panda with its
    /// kinematics, joint limits and a controlled stop (`[actuate] robot`).
    #[arg(long, value_enum)]
    pub robot: Option<RobotArg>,
}

/// `--wait`: the runtime's [`WaitMode`] by name, with its names listed in `--help`.
fn wait_mode_parser() -> impl clap::builder::TypedValueParser<Value = WaitMode> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(WaitMode::NAMES).try_map(|s| s.parse::<WaitMode>())
}

/// `--method`: a predictor's name from the registry (`intent::Method::NAMES`), so `--help`
/// lists every predictor there is.
pub fn method_parser() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(crate::intent::Method::NAMES)
}

/// `--robot`: the robots `actuate` can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RobotArg {
    /// A point that follows every command exactly.
    Point,
    /// The Franka Panda: kinematics, Franka's joint limits, a controlled stop.
    Panda,
}

impl From<RobotArg> for shared_intent_core::arm::RobotKind {
    fn from(r: RobotArg) -> Self {
        match r {
            RobotArg::Point => Self::Point,
            RobotArg::Panda => Self::Panda,
        }
    }
}

impl PipelineArgs {
    /// The config file (or the defaults) with the command-line overrides applied, validated.
    pub fn load(&self) -> anyhow::Result<PipelineConfig> {
        let mut cfg = match &self.config {
            Some(p) => PipelineConfig::load(p)?,
            None => PipelineConfig::default(),
        };
        if let Some(p) = &self.prefix {
            cfg.prefix = p.clone();
        }
        if let Some(r) = self.rate {
            cfg.rate_hz = r;
        }
        if let Some(w) = self.wait {
            cfg.wait.mode = w;
        }
        if let Some(p) = self.realtime {
            cfg.realtime_priority = p;
        }
        if let Some(r) = self.robot {
            cfg.actuate.robot = r.into();
        }
        cfg.validate().context("invalid pipeline configuration")?;
        Ok(cfg)
    }
}

/// Options of a single service process.
#[derive(Debug, Clone, clap::Args)]
pub struct ServiceArgs {
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Write the service's report (JSON) here when it stops.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// Do not print the report table on exit.
    #[arg(long)]
    pub quiet: bool,
}

impl ServiceArgs {
    /// Writes and prints the report as asked.
    pub fn finish(&self, report: &crate::runtime::report::ServiceReport) -> anyhow::Result<()> {
        if let Some(p) = &self.report {
            report.write(p)?;
        }
        if !self.quiet {
            eprint!("{}", report.table());
        }
        Ok(())
    }
}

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
