//! Errors of the intent layer: configurations that cannot be used, named by their field.

/// Why a predictor configuration or method name was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntentError {
    #[error("predictor config: {field}: {reason}")]
    InvalidConfig { field: String, reason: String },
    #[error("unknown prediction method {0:?} (expected one of amnesic, memory, spd, sdd)")]
    UnknownMethod(String),
}

pub(crate) fn invalid(field: &str, reason: String) -> IntentError {
    IntentError::InvalidConfig {
        field: field.to_string(),
        reason,
    }
}
