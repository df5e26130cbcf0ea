//! The parameters θ = {π^k, μ_ξ^k, Σ_ξ^k, A^k} of a SEDS model with its target at the origin.
//!
//! SEDS ties the velocity part of each Gaussian to its position part (Σ_ξ̇ξ = A Σ_ξ,
//! μ_ξ̇ = A μ_ξ, so b^k = 0), hence these four per component define the whole GMM that GMR
//! conditions on. Matrices are stored row-major as flat vectors so the JSON stays readable
//! and language-neutral.

use nalgebra::{DMatrix, SymmetricEigen};
use serde::{Deserialize, Serialize};

use super::BehaviorError;

/// Upper bound on mixture components: a parameter set holds at most this many, BIC searches
/// at most this many, and the evaluator's scratch space lives on the stack with this size.
/// It lives with the parameters rather than with [`super::Gmr`], which depends on them, so
/// that the imports between the two go one way.
pub const MAX_COMPONENTS: usize = 16;

/// The largest magnitude of any parameter value. Real models in any length unit are many
/// orders below it (μ and A in mm and 1/s are ~1e3, Σ in mm² ~1e8); values beyond it come
/// from corrupt or hand-edited files and would make f̂ overflow for ordinary inputs.
pub const MAX_MAGNITUDE: f64 = 1e12;

/// One Gaussian component of the mixture, in the form GMR needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Component {
    /// Mixing weight π^k, positive; the weights of a model sum to one.
    pub prior: f64,
    /// μ_ξ^k, length d.
    pub mu_x: Vec<f64>,
    /// Σ_ξ^k, d×d row-major, symmetric positive definite.
    pub sigma_x: Vec<f64>,
    /// A^k = Σ_ξ̇ξ^k (Σ_ξ^k)⁻¹, d×d row-major; stability needs A^k + A^kᵀ ≺ 0.
    pub a: Vec<f64>,
}

/// A complete SEDS parameter set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SedsParams {
    /// State dimension d, 2 or 3.
    pub dim: usize,
    pub components: Vec<Component>,
}

impl SedsParams {
    /// Checks shapes, finiteness, priors and positive-definiteness, naming the bad field.
    pub fn validate(&self) -> Result<(), BehaviorError> {
        let d = self.dim;
        if d != 2 && d != 3 {
            return Err(invalid("dim", format!("must be 2 or 3, got {d}")));
        }
        let k = self.components.len();
        if k == 0 || k > MAX_COMPONENTS {
            return Err(invalid(
                "components",
                format!("must hold 1..={MAX_COMPONENTS} components, got {k}"),
            ));
        }
        let mut prior_sum = 0.0;
        for (i, c) in self.components.iter().enumerate() {
            let field = |name: &str| format!("components[{i}].{name}");
            if !(c.prior.is_finite() && c.prior > 0.0) {
                return Err(invalid(
                    &field("prior"),
                    format!("must be positive, got {}", c.prior),
                ));
            }
            prior_sum += c.prior;
            for (name, v, len) in [
                ("mu_x", &c.mu_x, d),
                ("sigma_x", &c.sigma_x, d * d),
                ("a", &c.a, d * d),
            ] {
                if v.len() != len {
                    return Err(invalid(
                        &field(name),
                        format!("must have {len} values, got {}", v.len()),
                    ));
                }
                if let Some(j) = v.iter().position(|x| !x.is_finite()) {
                    return Err(invalid(&field(name), format!("value {j} is not finite")));
                }
                if let Some(j) = v.iter().position(|x| x.abs() > MAX_MAGNITUDE) {
                    return Err(invalid(
                        &field(name),
                        format!(
                            "value {j} ({:e}) is beyond ±{MAX_MAGNITUDE:e}, not a real model",
                            v[j]
                        ),
                    ));
                }
            }
            let s = DMatrix::from_row_slice(d, d, &c.sigma_x);
            if (&s - s.transpose()).abs().max() > 1e-9 * s.abs().max().max(1.0) {
                return Err(invalid(&field("sigma_x"), "is not symmetric".into()));
            }
            if s.cholesky().is_none() {
                return Err(invalid(
                    &field("sigma_x"),
                    "is not positive definite".into(),
                ));
            }
        }
        if (prior_sum - 1.0).abs() > 1e-6 {
            return Err(invalid(
                "components[].prior",
                format!("must sum to 1, sum to {prior_sum}"),
            ));
        }
        Ok(())
    }

    /// The largest eigenvalue of A^k + A^kᵀ over all k. Negative means every component
    /// contracts, which with b^k = 0 makes f̂ globally asymptotically stable at the origin
    /// (V(ξ) = ξᵀξ is a Lyapunov function: V̇ = Σ h_k ξᵀ(A^k + A^kᵀ)ξ / 2 < 0).
    pub fn max_sym_eig(&self) -> f64 {
        self.sym_eigs()
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The largest eigenvalue of A^k + A^kᵀ per component, so that a refusal can name the
    /// component that breaks stability.
    pub fn sym_eigs(&self) -> Vec<f64> {
        let d = self.dim;
        self.components
            .iter()
            .map(|c| {
                if c.a.len() != d * d {
                    return f64::NAN;
                }
                let a = DMatrix::from_row_slice(d, d, &c.a);
                let sym = &a + a.transpose();
                SymmetricEigen::new(sym).eigenvalues.max()
            })
            .collect()
    }

    /// The same dynamics in other length units: positions and velocities scaled by `s`
    /// leave A^k unchanged and scale μ by s and Σ by s². Used to bring a model learned in
    /// millimetres to the pipeline's metres.
    pub fn scaled(&self, s: f64) -> Self {
        let components = self
            .components
            .iter()
            .map(|c| Component {
                prior: c.prior,
                mu_x: c.mu_x.iter().map(|v| v * s).collect(),
                sigma_x: c.sigma_x.iter().map(|v| v * s * s).collect(),
                a: c.a.clone(),
            })
            .collect();
        Self {
            dim: self.dim,
            components,
        }
    }
}

fn invalid(field: &str, reason: String) -> BehaviorError {
    BehaviorError::InvalidModel {
        field: field.to_string(),
        reason,
    }
}
