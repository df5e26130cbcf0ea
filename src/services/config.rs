//! The pipeline configuration (TOML). Every service reads the same file, so one file
//! describes a whole deployment; every field has a default, so an empty file is valid.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::assist::AssistConfig;
use crate::intent::{Method, PredictorConfig};

pub use crate::runtime::config::{Budget, WaitConfig, WaitMode};

/// One budget per measured stage.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Budgets {
    pub end_to_end: Budget,
    pub inference: Budget,
    pub pose_to_infer: Budget,
    pub infer_to_blend: Budget,
    pub blend_to_actuate: Budget,
}

impl Default for Budgets {
    fn default() -> Self {
        let b = |value_us, percentile| Budget {
            value_us,
            percentile,
        };
        Self {
            end_to_end: b(250.0, 99.0),
            inference: b(100.0, 99.0),
            pose_to_infer: b(100.0, 99.0),
            infer_to_blend: b(100.0, 99.0),
            blend_to_actuate: b(100.0, 99.0),
        }
    }
}

/// Where the publisher's poses come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The simulated user on the scene: follows its own dynamics with noise, changes its mind.
    Sim,
    /// Replay of a CSV file of positions.
    Csv,
    /// One trial of the closed-loop study: the simulated operator looks at the robot (the
    /// actuator's state) and steers it (`publish.operator`).
    Operator,
}

/// The study trial the operator source runs (`publish.source = "operator"`): the same
/// scene, trial and seed give the same start, target, change of mind and operator noise as
/// `shared-intent study`. The actuator should start at the trial's start (`study
/// --pipeline` sets `actuate.start`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OperatorTrialConfig {
    /// One of the study's scenes (two-bins, collinear, unintended-right, table-4,
    /// unknown-goal) or a scene file (TOML).
    pub scene: String,
    /// Index of the trial in the scene.
    pub trial: usize,
    /// The study's seed.
    pub seed: u64,
    pub change_probability: f64,
    /// The trial ends (failed) after this long, s.
    pub max_time_s: f64,
    /// The operator's profile (its `seed` is the trial's, derived from the above).
    pub operator: crate::eval::operator::OperatorConfig,
}

impl Default for OperatorTrialConfig {
    fn default() -> Self {
        let study = crate::eval::study::StudyOptions::default();
        Self {
            scene: "two-bins".into(),
            trial: 0,
            seed: study.seed,
            change_probability: study.change_probability,
            max_time_s: study.max_time_s,
            operator: crate::eval::operator::OperatorConfig::default(),
        }
    }
}

/// Where `infer` places the observation and plans p_T from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanFrom {
    /// The hand pose: right when the device and the robot share a frame and the robot
    /// follows the hand (no assistance, or an open-loop replay).
    Hand,
    /// The robot's position (the actuator's state, moved on to the pose's capture time):
    /// where an assisted robot really is, so where p_T must start from. The window keeps the
    /// hand's velocity, the user's command u.
    Robot,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PublishConfig {
    pub source: SourceKind,
    /// CSV file to replay (source = "csv"): columns x,y,z in metres (a `t` column is ignored;
    /// rows are sent at `rate_hz`).
    pub csv: Option<PathBuf>,
    /// Goal file (CSV x,y,z per goal, metres); the default scene when absent.
    pub goals: Option<PathBuf>,
    /// Number of goals of the generated scene when no goal file is given.
    pub goal_count: usize,
    /// Poses to publish; 0 means until stopped (or the end of the CSV).
    pub poses: u64,
    /// Seed of the simulated user's noise.
    pub seed: u64,
    /// Wait for the downstream services to subscribe before the first pose, s (0: do not wait).
    pub wait_for_readers_s: f64,
    /// The study trial of `source = "operator"`.
    pub operator: OperatorTrialConfig,
}

impl Default for PublishConfig {
    fn default() -> Self {
        Self {
            source: SourceKind::Sim,
            csv: None,
            goals: None,
            goal_count: 2,
            poses: 0,
            seed: 7,
            wait_for_readers_s: 0.0,
            operator: OperatorTrialConfig::default(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InferConfig {
    /// Predictor by name (likelihood, sdd, spd, fusion, amnesic, memory); the default is
    /// [`crate::intent::DEFAULT_METHOD`], the one the closed-loop study chose.
    pub method: String,
    /// Model file; the embedded default model when absent.
    pub model: Option<PathBuf>,
    /// Where the observation is placed and p_T planned from.
    pub plan_from: PlanFrom,
    /// The predictors' settings: window N, ε, priors, per-method options.
    pub predictor: PredictorConfig,
    /// Keep learning the user: refit the model from the approaches infer sees, in a
    /// background thread, and swap each model that passes the stability check in between
    /// two steps (`run --adapt`; [`super::adaptation`]). The model above is the cold start.
    pub adapt: bool,
    /// `[infer.adaptation]`: how approaches are kept and refitted.
    pub adaptation: super::adaptation::AdaptationConfig,
}

impl Default for InferConfig {
    fn default() -> Self {
        Self {
            method: crate::intent::DEFAULT_METHOD.as_str().into(),
            model: None,
            plan_from: PlanFrom::Hand,
            predictor: PredictorConfig::default(),
            adapt: false,
            adaptation: super::adaptation::AdaptationConfig::default(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BlendConfig {
    /// An intent older than this (pose capture to now) is stale: the user passes through, µs.
    pub max_intent_age_us: u64,
}

impl Default for BlendConfig {
    fn default() -> Self {
        Self {
            max_intent_age_us: 5_000,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActuateConfig {
    /// With no command for this long the arm commands zero velocity (safe stop), ms.
    pub command_timeout_ms: u64,
    /// Log every executed command to this CSV file.
    pub log: Option<PathBuf>,
    /// Write the end-to-end latency as an HdrHistogram interval log (1 s intervals).
    pub hdr_log: Option<PathBuf>,
    /// Initial end-effector position, metres.
    pub start: [f64; 3],
    /// The robot at the end of the pipeline: a point that follows every command exactly, or
    /// the Franka Panda with its kinematics and limits (`shared_intent_core::arm`).
    pub robot: RobotKind,
    /// The arm's base turned about z in the pipeline's frame, rad (π/2: the arm reaches
    /// along +y, from the scenes' start positions towards their goals). The base is placed
    /// so that the arm's home configuration puts the hand at `start`.
    pub arm_yaw: f64,
    /// Where the arm's home pose puts the hand, pipeline frame: the base is placed so, and
    /// the arm drives to `start` before the run. Best the middle of the scene, so that the
    /// whole scene lies in the arm's reach (default: at `start`; `run` sets the simulated
    /// scene's middle).
    pub arm_centre: Option<[f64; 3]>,
    /// A box the hand may not leave; every command is bounded by it (none: unbounded).
    pub workspace: Option<WorkspaceConfig>,
}

pub use shared_intent_core::arm::RobotKind;

/// The scene's obstacles (`[obstacles]`): spheres in the pipeline's frame, metres. infer
/// modulates its plan around them and actuate holds every command out of their margin
/// (`assist::Obstacles`: Khansari-Zadeh & Billard's modulation, and a virtual fixture in
/// the manner of the workspace box).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObstacleConfig {
    /// `[{ center = [x, y, z], radius = r }, …]`, at most `assist::MAX_OBSTACLES`.
    pub spheres: Vec<shared_intent_core::assist::Sphere>,
    /// Every sphere is inflated by this much, m: the plan keeps outside it and the robot
    /// stops at it. 2 cm: a hand's tremor and the arm's tracking error stay well inside it.
    pub margin: f64,
    /// Hold the executed command out of the margin (the virtual fixture). Off, only the plan
    /// goes around: the operator may still drive the robot into an obstacle.
    pub fixture: bool,
}

impl Default for ObstacleConfig {
    fn default() -> Self {
        Self {
            spheres: Vec::new(),
            margin: shared_intent_core::assist::DEFAULT_MARGIN_M,
            fixture: true,
        }
    }
}

impl ObstacleConfig {
    /// The set the stages use; the fixture approaches at the workspace's gain.
    pub fn build(
        &self,
    ) -> Result<shared_intent_core::assist::Obstacles, shared_intent_core::assist::ObstacleError>
    {
        shared_intent_core::assist::Obstacles::new(
            &self.spheres,
            self.margin,
            WORKSPACE_APPROACH_GAIN,
        )
    }
}

/// The workspace box, pipeline frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceConfig {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

/// The velocity towards a workspace wall is at most this times the distance to it, 1/s: at
/// 10 the hand covers at most a tenth of the remaining distance per 10 ms.
pub const WORKSPACE_APPROACH_GAIN: f64 = shared_intent_core::assist::DEFAULT_APPROACH_GAIN;

impl WorkspaceConfig {
    /// The box an arm whose home pose is at `centre` reaches comfortably: 0.20 m back and
    /// 0.25 m forward along its reach, 0.35 m to either side, 0.10 m down and 0.10 m up
    /// (where every joint stays well inside its limits: `core/src/arm/panda.rs`), turned by
    /// `yaw` into the pipeline's frame (the axis-aligned box around it).
    pub fn arm_reach(centre: [f64; 3], yaw: f64) -> Self {
        let start = centre;
        let (s, c) = yaw.sin_cos();
        let (mut min, mut max) = (start, start);
        for (fx, fy) in [(-0.20, -0.35), (-0.20, 0.35), (0.25, -0.35), (0.25, 0.35)] {
            let p = [start[0] + c * fx - s * fy, start[1] + s * fx + c * fy];
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        min[2] = start[2] - 0.10;
        max[2] = start[2] + 0.10;
        Self { min, max }
    }

    pub fn build(
        &self,
    ) -> Result<shared_intent_core::arm::Workspace, shared_intent_core::arm::WorkspaceError> {
        shared_intent_core::arm::Workspace::new(self.min, self.max, WORKSPACE_APPROACH_GAIN)
    }
}

impl Default for ActuateConfig {
    fn default() -> Self {
        Self {
            command_timeout_ms: 100,
            log: None,
            hdr_log: None,
            start: [0.0; 3],
            robot: RobotKind::Point,
            arm_yaw: shared_intent_core::arm::DEFAULT_ARM_YAW,
            arm_centre: None,
            workspace: None,
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PipelineConfig {
    /// Service-name prefix; two pipelines with different prefixes never see each other.
    pub prefix: String,
    /// Pose rate, Hz.
    pub rate_hz: f64,
    /// Subscriber queue depth of every topic: how many messages a slow reader may fall behind
    /// before the oldest are overwritten (and counted as lost). 512 rides out stalls of half a
    /// second at 1 kHz (with 64, a 10-min soak on a 2-core machine under load 10 lost 26
    /// commands in stalls of up to 114 ms); the stages still act on the newest input only.
    pub queue_depth: usize,
    pub wait: WaitConfig,
    /// The base SCHED_FIFO priority (1-99) of the service processes, 0 for the normal
    /// scheduler (under wait mode `auto`, 0 means `scheduling::AUTO_REALTIME_PRIORITY`;
    /// choose `event` or `hybrid` explicitly to run without real-time priority). With
    /// `wait.chain_priority` each stage runs above the stages it feeds, up to base + 4.
    /// A woken real-time process runs at once instead of queueing behind other work, which
    /// is what decides the tail latency on a busy machine. Refused with spinning (a
    /// spinning real-time process would monopolise a core).
    pub realtime_priority: u8,
    pub budgets: Budgets,
    pub publish: PublishConfig,
    pub infer: InferConfig,
    pub blend: BlendConfig,
    pub actuate: ActuateConfig,
    pub assist: AssistConfig,
    /// Obstacles the plan goes around and the robot never enters (`[obstacles]`).
    pub obstacles: ObstacleConfig,
    /// The ROS 2 bridge's topics and checks (`shared-intent ros2`, `run --ros2`).
    pub ros2: shared_intent_ros2::Ros2Config,
    /// The two-host bridge (`shared-intent bridge`, feature `zenoh`).
    pub bridge: super::bridge_config::BridgeConfig,
}

impl Default for PipelineConfig {
    fn default() -> Self {
        Self {
            prefix: ipc_types::DEFAULT_PREFIX.into(),
            rate_hz: 50.0,
            queue_depth: 512,
            wait: WaitConfig::default(),
            realtime_priority: 0,
            budgets: Budgets::default(),
            publish: PublishConfig::default(),
            infer: InferConfig::default(),
            blend: BlendConfig::default(),
            actuate: ActuateConfig::default(),
            assist: AssistConfig::default(),
            obstacles: ObstacleConfig::default(),
            ros2: Default::default(),
            bridge: Default::default(),
        }
    }
}

/// A configuration value that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read config {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("config {path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("config field {field}: {reason}")]
    Invalid { field: String, reason: String },
    /// As `Invalid`, for a value read from a file: names the file and, when the key is
    /// written there, its line.
    #[error("config {path}{}: field {field}: {reason}", .line.map_or(String::new(), |l| format!(", line {l}")))]
    InvalidIn {
        path: PathBuf,
        line: Option<usize>,
        field: String,
        reason: String,
    },
}

fn invalid(field: &str, reason: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        field: field.into(),
        reason: reason.into(),
    }
}

impl PipelineConfig {
    /// Reads and validates a TOML file; errors name the file, the line and the field.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let bytes = std::fs::read(path).map_err(|source| ConfigError::Io {
            path: path.into(),
            source,
        })?;
        let text = std::str::from_utf8(&bytes).map_err(|e| ConfigError::Parse {
            path: path.into(),
            message: format!(
                "not UTF-8 text (invalid byte at offset {}, line {})",
                e.valid_up_to(),
                bytes[..e.valid_up_to()]
                    .iter()
                    .filter(|&&b| b == b'\n')
                    .count()
                    + 1
            ),
        })?;
        Self::from_toml(text, path)
    }

    /// Parses and validates TOML text; `path` names the origin in errors. A syntax or type
    /// error names the line (toml's message) and the field; a value refused by
    /// [`Self::validate`] names the field and the line where the file sets it.
    pub fn from_toml(text: &str, path: &Path) -> Result<Self, ConfigError> {
        let de = toml::Deserializer::new(text);
        let cfg: Self = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let message = e.into_inner().to_string();
            ConfigError::Parse {
                path: path.into(),
                message: if field.is_empty() || field == "." {
                    message
                } else {
                    format!("field {field}: {message}")
                },
            }
        })?;
        cfg.validate().map_err(|e| match e {
            ConfigError::Invalid { field, reason } => ConfigError::InvalidIn {
                path: path.into(),
                line: key_line(text, &field),
                field,
                reason,
            },
            other => other,
        })?;
        Ok(cfg)
    }

    /// The TOML text of this config (what `run` hands to its children).
    pub fn to_toml(&self) -> String {
        // Plain data with finite floats always serialises.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        self.bridge
            .validate()
            .map_err(|(field, reason)| invalid(&field, reason))?;
        ipc_types::ServiceNames::new(&self.prefix).map_err(|e| invalid("prefix", e.to_string()))?;
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 100_000.0) {
            return Err(invalid(
                "rate_hz",
                format!("must be in (0, 100000], got {}", self.rate_hz),
            ));
        }
        if self.realtime_priority > 99 {
            return Err(invalid("realtime_priority", "must be in 0..=99"));
        }
        if self.realtime_priority > 0 && self.wait.mode == WaitMode::Spin {
            return Err(invalid(
                "realtime_priority",
                "cannot be combined with wait mode spin (it would monopolise a core)",
            ));
        }
        if !(1..=4096).contains(&self.queue_depth) {
            return Err(invalid("queue_depth", "must be in 1..=4096"));
        }
        for (name, b) in [
            ("budgets.end_to_end", self.budgets.end_to_end),
            ("budgets.inference", self.budgets.inference),
            ("budgets.pose_to_infer", self.budgets.pose_to_infer),
            ("budgets.infer_to_blend", self.budgets.infer_to_blend),
            ("budgets.blend_to_actuate", self.budgets.blend_to_actuate),
        ] {
            if !(b.value_us.is_finite() && b.value_us > 0.0) {
                return Err(invalid(name, "value_us must be positive"));
            }
            if !(b.percentile > 0.0 && b.percentile <= 100.0) {
                return Err(invalid(name, "percentile must be in (0, 100]"));
            }
        }
        self.ros2
            .validate()
            .map_err(|(field, reason)| invalid(field, reason))?;
        self.obstacles
            .build()
            .map_err(|e| invalid("obstacles", e.to_string()))?;
        self.infer
            .method
            .parse::<Method>()
            .map_err(|e| invalid("infer.method", e.to_string()))?;
        self.infer.predictor.validate().map_err(|e| match e {
            crate::intent::IntentError::InvalidConfig { field, reason } => {
                invalid(&format!("infer.predictor.{field}"), reason)
            }
            other => invalid("infer.predictor", other.to_string()),
        })?;
        self.infer.adaptation.options().map_err(|e| match e {
            crate::behavior::adapt::AdaptError::Config { field, reason } => {
                invalid(&format!("infer.adaptation.{field}"), reason)
            }
            other => invalid("infer.adaptation", other.to_string()),
        })?;
        if self.publish.goal_count == 0 || self.publish.goal_count > ipc_types::MAX_GOALS {
            return Err(invalid(
                "publish.goal_count",
                format!("must be in 1..={}", ipc_types::MAX_GOALS),
            ));
        }
        if self.publish.source == SourceKind::Operator {
            let t = &self.publish.operator;
            crate::eval::study::Scene::load(&t.scene, self.rate_hz)
                .map_err(|e| invalid("publish.operator.scene", e.to_string()))?;
            if !(t.max_time_s.is_finite() && t.max_time_s > 0.0 && t.max_time_s <= 600.0) {
                return Err(invalid(
                    "publish.operator.max_time_s",
                    "must be in (0, 600] s",
                ));
            }
            if !(0.0..=1.0).contains(&t.change_probability) {
                return Err(invalid(
                    "publish.operator.change_probability",
                    "must be in [0, 1]",
                ));
            }
            t.operator.validate().map_err(|e| {
                invalid(&format!("publish.operator.operator.{}", e.field), e.reason)
            })?;
        }
        let w = self.publish.wait_for_readers_s;
        if !(w.is_finite() && (0.0..=3600.0).contains(&w)) {
            return Err(invalid(
                "publish.wait_for_readers_s",
                format!("must be in [0, 3600] s, got {w}"),
            ));
        }
        if self.publish.source == SourceKind::Csv && self.publish.csv.is_none() {
            return Err(invalid("publish.csv", "source = \"csv\" needs a csv file"));
        }
        if self.blend.max_intent_age_us == 0 {
            return Err(invalid("blend.max_intent_age_us", "must be positive"));
        }
        if self.actuate.command_timeout_ms == 0 {
            return Err(invalid("actuate.command_timeout_ms", "must be positive"));
        }
        if self.actuate.start.iter().any(|v| !v.is_finite()) {
            return Err(invalid("actuate.start", "must be finite"));
        }
        if !self.actuate.arm_yaw.is_finite() {
            return Err(invalid("actuate.arm_yaw", "must be finite"));
        }
        if let Some(w) = &self.actuate.workspace {
            let box_ = w
                .build()
                .map_err(|e| invalid("actuate.workspace", e.to_string()))?;
            if !box_.contains(self.actuate.start) {
                return Err(invalid(
                    "actuate.workspace",
                    format!("does not contain actuate.start = {:?}", self.actuate.start),
                ));
            }
        }
        self.assist
            .validate()
            .map_err(|e| invalid(&format!("assist.{}", e.field), e.reason))?;
        Ok(())
    }

    /// The pose period, ns.
    pub fn period_ns(&self) -> u64 {
        (1e9 / self.rate_hz).round() as u64
    }
}

/// The line (1-based) where `text` sets `field` (a dotted path such as
/// `infer.predictor.window` or `infer.predictor.priors[1]`); the line of the deepest table
/// on the path that is present when the key itself is not, `None` when nothing is.
fn key_line(text: &str, field: &str) -> Option<usize> {
    let doc = toml_edit::ImDocument::parse(text).ok()?;
    let mut table: &dyn toml_edit::TableLike = doc.as_table();
    let mut span = None;
    for seg in field.split('.') {
        let name = seg.split('[').next().unwrap_or(seg);
        let Some((key, item)) = table.get_key_value(name) else {
            break;
        };
        span = key.span().or_else(|| item.span()).or(span);
        match item.as_table_like() {
            Some(t) => table = t,
            None => break,
        }
    }
    let start = span?.start;
    Some(text.get(..start)?.matches('\n').count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_and_round_trips() {
        let cfg: PipelineConfig = toml::from_str("").unwrap();
        assert_eq!(cfg, PipelineConfig::default());
        let back: PipelineConfig = toml::from_str(&cfg.to_toml()).unwrap();
        assert_eq!(back, cfg);
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn errors_name_file_line_and_field() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.toml");
        std::fs::write(&p, "rate_hz = 50.0\n[wait]\nmode = \"sleepy\"\n").unwrap();
        let e = PipelineConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("c.toml") && e.contains("line 3"), "{e}");
        std::fs::write(&p, "rate_hz = -1.0\n").unwrap();
        let e = PipelineConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("rate_hz"), "{e}");
        std::fs::write(&p, "[assist]\nalpha_max = 2.0\n").unwrap();
        let e = PipelineConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("assist.alpha_max"), "{e}");
        std::fs::write(&p, "bogus = 1\n").unwrap();
        let e = PipelineConfig::load(&p).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
    }
}

#[cfg(test)]
mod example_tests {
    use super::*;

    /// The example in config/ must stay loadable and equal to the defaults it documents.
    #[test]
    fn the_example_config_is_the_default() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("config/pipeline.toml");
        let cfg = PipelineConfig::load(&path).unwrap();
        assert_eq!(cfg, PipelineConfig::default());
    }
}
