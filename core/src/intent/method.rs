//! The goal predictors by name, as configs and command lines spell them (the names
//! themselves are the registry's, `registry.rs`).

use std::fmt;
use std::str::FromStr;

pub use super::registry::Method;
use super::IntentError;

/// The predictor `run` and `infer` use unless told otherwise: the one the closed-loop
/// study's search chose with the default arbitration (BENCHMARKS.md, "Closed-loop assistance
/// study").
pub const DEFAULT_METHOD: Method = Method::Likelihood;

impl Method {
    /// Parses a comma-separated list such as `"amnesic,spd"`; duplicates are kept once.
    pub fn parse_list(s: &str) -> Result<Vec<Method>, IntentError> {
        let mut out = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let m: Method = part.parse()?;
            if !out.contains(&m) {
                out.push(m);
            }
        }
        if out.is_empty() {
            return Err(IntentError::UnknownMethod(s.to_string()));
        }
        Ok(out)
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Method {
    type Err = IntentError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::from_name(s.trim().to_ascii_lowercase().as_str())
            .ok_or_else(|| IntentError::UnknownMethod(s.to_string()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_names() {
        for m in Method::ALL {
            assert_eq!(m.to_string().parse::<Method>(), Ok(m));
            let json = serde_json::to_string(&m).unwrap_or_default();
            assert_eq!(json, format!("\"{m}\""));
        }
        assert!("dtw".parse::<Method>().is_err());
        assert_eq!(
            Method::parse_list("sdd, spd,sdd"),
            Ok(vec![Method::Sdd, Method::Spd])
        );
        assert!(Method::parse_list(" , ").is_err());
    }
}
