//! The names of the goal predictors, as configs and command lines spell them.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::IntentError;

/// A goal-prediction method (paper: SDD and SPD; baselines amnesic and memory-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Nearest goal wins; no history.
    Amnesic,
    /// Dragan & Srinivasa's whole-path predictor (paper eq. 13).
    Memory,
    /// Short-term path distance (eq. 7).
    Spd,
    /// Short-term directionality deviation (eq. 8).
    Sdd,
    /// The product of the SDD and SPD posteriors (not in the paper; see `fusion.rs`).
    Fusion,
    /// The window's likelihood under the model's own joint density (see `likelihood.rs`).
    Likelihood,
}

/// The predictor `run` and `infer` use unless told otherwise: the one the closed-loop
/// study's search chose with the default arbitration (BENCHMARKS.md, "Closed-loop assistance
/// study").
pub const DEFAULT_METHOD: Method = Method::Likelihood;

impl Method {
    /// Every method, in the order reports list them (baselines first, as in the paper's figures).
    pub const ALL: [Method; 6] = [
        Method::Amnesic,
        Method::Memory,
        Method::Spd,
        Method::Sdd,
        Method::Fusion,
        Method::Likelihood,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Method::Amnesic => "amnesic",
            Method::Memory => "memory",
            Method::Spd => "spd",
            Method::Sdd => "sdd",
            Method::Fusion => "fusion",
            Method::Likelihood => "likelihood",
        }
    }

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
        match s.trim().to_ascii_lowercase().as_str() {
            "amnesic" => Ok(Method::Amnesic),
            "memory" | "memory-based" => Ok(Method::Memory),
            "spd" => Ok(Method::Spd),
            "sdd" => Ok(Method::Sdd),
            "fusion" => Ok(Method::Fusion),
            "likelihood" => Ok(Method::Likelihood),
            _ => Err(IntentError::UnknownMethod(s.to_string())),
        }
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
