//! The registry: the one table of the goal predictors. Each line names a predictor's variant
//! of [`Method`], its name (as configs and command lines spell it, with any aliases), its
//! wire code (`Intent::method` in the contract: decoded by other languages, so never
//! renumbered) and how to build it. The enum, its names, its codes and [`build_predictor`]
//! are all generated from the table, so adding a predictor is its own file and one line here.

use std::sync::Arc;

use super::{
    amnesic::Amnesic, fusion::Fusion, likelihood::Likelihood, memory_based::MemoryBased, sdd::Sdd,
    spd::Spd, GoalPredictor, PredictorConfig,
};
use crate::behavior::Gmr;

macro_rules! predictors {
    ($(
        $(#[$doc:meta])*
        $variant:ident = $name:literal $(| $alias:literal)*, code $code:literal,
            |$cfg:ident, $gmr:ident| $build:expr;
    )+) => {
        /// A goal-prediction method (paper: SDD and SPD; baselines amnesic and memory-based),
        /// one per line of the registry (`registry.rs`).
        #[derive(
            Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord,
            serde::Serialize, serde::Deserialize,
        )]
        #[serde(rename_all = "lowercase")]
        pub enum Method {
            $($(#[$doc])* $variant,)+
        }

        impl Method {
            /// Every method, in the registry's order (the order reports list them: baselines
            /// first, as in the paper's figures).
            pub const ALL: [Method; [$($name),+].len()] = [$(Method::$variant),+];
            /// Their names, in the same order.
            pub const NAMES: [&'static str; [$($name),+].len()] = [$($name),+];

            pub const fn as_str(self) -> &'static str {
                match self {
                    $(Method::$variant => $name,)+
                }
            }

            /// The code written to `Intent::method` (`ipc_types::method_codes`).
            pub const fn wire_code(self) -> u32 {
                match self {
                    $(Method::$variant => $code,)+
                }
            }

            /// The method of a wire code, if it is one.
            pub fn from_wire_code(code: u32) -> Option<Method> {
                Method::ALL.into_iter().find(|m| m.wire_code() == code)
            }

            /// The method a name or alias spells (lowercase, trimmed).
            pub(super) fn from_name(name: &str) -> Option<Method> {
                match name {
                    $($name $(| $alias)* => Some(Method::$variant),)+
                    _ => None,
                }
            }
        }

        /// Builds a predictor with its buffers preallocated. `cfg` should have been validated
        /// (`PredictorConfig::validate`); the baselines ignore `gmr`. Call `set_goals` before
        /// `step`.
        pub fn build_predictor(
            method: Method,
            cfg: &PredictorConfig,
            gmr: Arc<Gmr>,
        ) -> Box<dyn GoalPredictor> {
            match method {
                $(Method::$variant => {
                    let ($cfg, $gmr) = (cfg, gmr);
                    $build
                })+
            }
        }
    };
}

predictors! {
    /// Nearest goal wins; no history.
    Amnesic = "amnesic", code 2, |cfg, _gmr| Box::new(Amnesic::new(cfg));
    /// Dragan & Srinivasa's whole-path predictor (paper eq. 13).
    Memory = "memory" | "memory-based", code 3, |cfg, _gmr| Box::new(MemoryBased::new(cfg));
    /// Short-term path distance (eq. 7).
    Spd = "spd", code 1, |cfg, gmr| Box::new(Spd::new(cfg, gmr));
    /// Short-term directionality deviation (eq. 8).
    Sdd = "sdd", code 0, |cfg, gmr| Box::new(Sdd::new(cfg, gmr));
    /// The product of the SDD and SPD posteriors (not in the paper; see `fusion.rs`).
    Fusion = "fusion", code 4, |cfg, gmr| Box::new(Fusion::new(cfg, gmr));
    /// The window's likelihood under the model's own joint density (see `likelihood.rs`).
    Likelihood = "likelihood", code 5, |cfg, gmr| Box::new(Likelihood::new(cfg, gmr));
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_wire_codes_are_unique_and_round_trip() {
        for (i, m) in Method::ALL.into_iter().enumerate() {
            assert_eq!(Method::NAMES[i], m.as_str());
            assert_eq!(Method::from_wire_code(m.wire_code()), Some(m));
            assert_eq!(Method::from_name(m.as_str()), Some(m));
            for other in &Method::ALL[i + 1..] {
                assert_ne!(m.wire_code(), other.wire_code(), "{m} and {other}");
            }
        }
        assert_eq!(Method::from_name("memory-based"), Some(Method::Memory));
        assert_eq!(Method::from_wire_code(99), None);
    }
}
