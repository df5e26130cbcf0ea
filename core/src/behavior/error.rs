use std::path::PathBuf;

/// A learning setting that cannot give a model, named by its field (`components`,
/// `preprocessing.subsample`, `tuning.delta`, …). Settings are checked as a whole before a fit
/// starts (as linfa checks its params), so a bad value is refused at once, not after
/// minutes of EM, and never silently replaced by a different value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid learning option {field}: {reason}")]
pub struct LearnConfigError {
    /// The path of the field in [`LearnOptions`](super::LearnOptions) or, prefixed
    /// `tuning.`, in [`SedsTuning`](super::SedsTuning).
    pub field: &'static str,
    pub reason: String,
}

impl LearnConfigError {
    pub(crate) fn new(field: &'static str, reason: impl Into<String>) -> Self {
        Self {
            field,
            reason: reason.into(),
        }
    }
}

/// Everything that can go wrong loading data, learning or loading a model.
#[derive(Debug, thiserror::Error)]
pub enum BehaviorError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("invalid model: {field} {reason}")]
    InvalidModel { field: String, reason: String },
    #[error("{path}: invalid model: {field} {reason}")]
    ModelInvalidField {
        path: PathBuf,
        field: String,
        reason: String,
    },
    #[error("{path}: model file is truncated (ends at line {line}, column {column})")]
    ModelTruncated {
        path: PathBuf,
        line: usize,
        column: usize,
    },
    #[error("{path}: model file is corrupt (line {line}, column {column}): {reason}")]
    ModelCorrupt {
        path: PathBuf,
        line: usize,
        column: usize,
        reason: String,
    },
    #[error("{path}: not a shared-intent model file (format field is {})", .found.as_deref().map_or("missing".to_string(), |f| format!("{f:?}")))]
    ModelNotAModel {
        path: PathBuf,
        found: Option<String>,
    },
    #[error("{path}: model file version {} is not supported (this build reads version {expected})", .found.map_or("missing or not a whole number".to_string(), |v| v.to_string()))]
    ModelWrongVersion {
        path: PathBuf,
        found: Option<u64>,
        expected: u32,
    },
    #[error("model is not globally asymptotically stable: components[{component}].a: max eigenvalue of A^kᵀP + PA^k (P = I for SEDS) is {max_sym_eig} (must be < 0)")]
    Unstable { component: usize, max_sym_eig: f64 },
    #[error("{path}: model is not globally asymptotically stable: components[{component}].a: max eigenvalue of A^kᵀP + PA^k (P = I for SEDS) is {max_sym_eig} (must be < 0)")]
    ModelUnstable {
        path: PathBuf,
        component: usize,
        max_sym_eig: f64,
    },
    #[error("{path}: {reason}")]
    DemoHeader { path: PathBuf, reason: String },
    #[error("{path}: line {line}: {reason}")]
    DemoValue {
        path: PathBuf,
        line: u64,
        reason: String,
    },
    #[error("{path}: line {line}: mixed dimensions: {reason}")]
    DemoMixedDimensions {
        path: PathBuf,
        line: u64,
        reason: String,
    },
    #[error("{path}: demonstration {demo} has {samples} samples; at least 3 are needed")]
    DemoTooShort {
        path: PathBuf,
        demo: usize,
        samples: usize,
    },
    #[error("{path}: no demonstrations (the file has a header but no data rows)")]
    NoDemos { path: PathBuf },
    #[error("demonstration selection {first}-{last}: {reason}")]
    DemoSelection {
        first: usize,
        last: usize,
        reason: String,
    },
    /// A learning setting refused by [`LearnOptions::check`](super::LearnOptions::check) or
    /// [`SedsTuning::check`](super::SedsTuning::check), before any data was touched.
    #[error(transparent)]
    Config(#[from] LearnConfigError),
    #[error("{components} components need at least {needed} samples ({parameters} free parameters), but the data has {samples}; use fewer components or more data")]
    TooManyComponents {
        components: usize,
        samples: usize,
        parameters: usize,
        needed: usize,
    },
    #[error("learning failed: {reason}")]
    Learning { reason: String },
}
