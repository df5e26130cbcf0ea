//! Model files: a learned model with everything needed to trust and reproduce it.
//!
//! JSON via serde. The file carries a format tag and version so that a reader can refuse a
//! file it does not understand with a message that says so, instead of a confusing field
//! error; the preprocessing and the training report travel with the parameters.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use nalgebra::{DMatrix, SymmetricEigen};

use super::gmr::Gmr;
use super::lpv_tuning::LpvTuning;
use super::params::SedsParams;
use super::preprocess::Preprocessing;
use super::seds::SedsTuning;
use super::BehaviorError;

/// The value of the `format` field of every model file.
pub const MODEL_FORMAT: &str = "shared-intent-model";
/// The model file version this build writes and reads.
pub const MODEL_VERSION: u32 = 1;

/// What happened during learning.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainingReport {
    /// "mse" or "likelihood".
    pub objective: String,
    pub components: usize,
    /// BIC per K tried, when K was chosen automatically.
    pub bic: Vec<(usize, f64)>,
    pub iterations: usize,
    /// Final value of the objective, in the normalised units learning works in (positions
    /// and velocities divided by their RMS), so comparable across data sets.
    pub final_cost: f64,
    pub train_vrmse: f64,
    /// ė on the training demonstrations (mean 1 − cos between f̂ and the recorded
    /// velocity): how closely demonstrated motion follows the model's directions, which
    /// is what the likelihood predictor's `inside_from_model` calibrates its directions
    /// by. Absent in files written before it was recorded, and in imported models.
    pub train_edot: Option<f64>,
    pub max_sym_eig: f64,
    pub samples: usize,
    pub demos: usize,
    pub seconds: f64,
    /// Seed of the k-means++ initialisation.
    pub seed: u64,
    /// Why the optimiser stopped.
    pub stop: String,
    /// Warnings raised while loading or preparing the demonstrations.
    pub warnings: Vec<String>,
    /// The regularisation the fit used.
    pub tuning: Option<SedsTuning>,
    /// The LPV-DS learner's settings, for a model it learned. `max_sym_eig` is then the
    /// largest eigenvalue of A^kᵀP + PA^k (the learned Lyapunov condition).
    pub lpv: Option<LpvTuning>,
}

/// Which learner made a model. Files written before LPV-DS existed have no `learner` field
/// and are SEDS models (P = I).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Learner {
    /// SEDS: A^k + A^kᵀ ≺ 0, V(ξ) = ξᵀξ.
    #[default]
    Seds,
    /// LPV-DS: A^kᵀP + PA^k ≺ 0 for the learned P, V(ξ) = ξᵀPξ.
    Lpv,
}

impl Learner {
    pub fn name(self) -> &'static str {
        match self {
            Learner::Seds => "seds",
            Learner::Lpv => "lpv",
        }
    }
}

/// Unknown keys are refused at every level: a hand-edited typo (`prior` spelled `priors`)
/// must not silently fall back to a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFileBody {
    format: String,
    version: u32,
    dim: usize,
    params: SedsParams,
    preprocessing: Preprocessing,
    training: TrainingReport,
    #[serde(default)]
    learner: Learner,
    /// P of the Lyapunov function V(ξ) = ξᵀPξ, d×d row-major; absent means P = I.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    lyapunov: Option<Vec<f64>>,
}

/// A learned, validated and stable model, ready to evaluate.
#[derive(Debug, Clone)]
pub struct Model {
    pub params: SedsParams,
    pub preprocessing: Preprocessing,
    pub training: TrainingReport,
    pub learner: Learner,
    /// P of the stability certificate V(ξ) = ξᵀPξ (d×d row-major; the identity for SEDS).
    pub lyapunov: Vec<f64>,
    gmr: Gmr,
}

impl Model {
    /// Builds a SEDS model (P = I), refusing parameters that are invalid or not provably
    /// stable.
    pub fn new(
        params: SedsParams,
        preprocessing: Preprocessing,
        training: TrainingReport,
    ) -> Result<Self, BehaviorError> {
        Self::with_lyapunov(params, preprocessing, training, Learner::Seds, None)
    }

    /// Builds a model whose stability certificate is V(ξ) = ξᵀPξ (`lyapunov` = P row-major,
    /// `None` = I): every component must satisfy A^kᵀP + PA^k ≺ 0, which with b^k = 0 makes
    /// V̇ = Σ_k h_k ξᵀ(A^kᵀP + PA^k)ξ < 0 away from the origin.
    pub fn with_lyapunov(
        params: SedsParams,
        preprocessing: Preprocessing,
        training: TrainingReport,
        learner: Learner,
        lyapunov: Option<Vec<f64>>,
    ) -> Result<Self, BehaviorError> {
        let gmr = Gmr::new(&params)?.with_train_edot(training.train_edot);
        let d = params.dim;
        let p = match lyapunov {
            None => DMatrix::identity(d, d),
            Some(p) => validated_lyapunov(&p, d)?,
        };
        if let Some((component, &max_sym_eig)) = lyapunov_eigs(&params, &p)
            .iter()
            .enumerate()
            .find(|(_, e)| e.is_nan() || **e >= 0.0)
        {
            return Err(BehaviorError::Unstable {
                component,
                max_sym_eig,
            });
        }
        Ok(Self {
            params,
            preprocessing,
            training,
            learner,
            lyapunov: (0..d * d).map(|i| p[(i / d, i % d)]).collect(),
            gmr,
        })
    }

    /// The largest eigenvalue of A^kᵀP + PA^k over the components (for SEDS, P = I, this
    /// is max eig(A^k + A^kᵀ)); negative proves global asymptotic stability.
    pub fn lyapunov_max_eig(&self) -> f64 {
        let d = self.params.dim;
        let p = DMatrix::from_row_slice(d, d, &self.lyapunov);
        lyapunov_eigs(&self.params, &p)
            .into_iter()
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// The precomputed evaluator f̂.
    pub fn gmr(&self) -> &Gmr {
        &self.gmr
    }

    pub fn dim(&self) -> usize {
        self.params.dim
    }

    /// Serialises to the JSON model format.
    pub fn to_json(&self) -> String {
        let body = ModelFileBody {
            format: MODEL_FORMAT.into(),
            version: MODEL_VERSION,
            dim: self.params.dim,
            params: self.params.clone(),
            preprocessing: self.preprocessing.clone(),
            training: self.training.clone(),
            learner: self.learner,
            lyapunov: (self.learner != Learner::Seds).then(|| self.lyapunov.clone()),
        };
        // Serialising plain data with finite floats cannot fail.
        serde_json::to_string_pretty(&body).unwrap_or_default()
    }

    /// Parses a model from JSON text; `origin` names the source in errors. Every refusal
    /// names the file and either the line and column (syntax, types) or the field (values).
    pub fn from_json(text: &str, origin: &Path) -> Result<Self, BehaviorError> {
        let file = || origin.to_path_buf();
        let syntax = |e: serde_json::Error| {
            if e.is_eof() {
                BehaviorError::ModelTruncated {
                    path: file(),
                    line: e.line(),
                    column: e.column(),
                }
            } else {
                BehaviorError::ModelCorrupt {
                    path: file(),
                    line: e.line(),
                    column: e.column(),
                    reason: without_position(&e),
                }
            }
        };
        // Format and version first, so that a file of another kind or version gets that
        // message rather than a field error about whatever differs.
        let value: serde_json::Value = serde_json::from_str(text).map_err(syntax)?;
        match value.get("format").and_then(|v| v.as_str()) {
            Some(MODEL_FORMAT) => {}
            other => {
                return Err(BehaviorError::ModelNotAModel {
                    path: file(),
                    found: other.map(str::to_string),
                })
            }
        }
        match value.get("version").and_then(|v| v.as_u64()) {
            Some(v) if v == u64::from(MODEL_VERSION) => {}
            other => {
                return Err(BehaviorError::ModelWrongVersion {
                    path: file(),
                    found: other,
                    expected: MODEL_VERSION,
                })
            }
        }
        drop(value);
        // Parse the text again (not the Value) so type errors keep their line and column,
        // and through serde_path_to_error so they also name the field.
        let mut de = serde_json::Deserializer::from_str(text);
        let body: ModelFileBody = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            BehaviorError::ModelCorrupt {
                path: file(),
                line: inner.line(),
                column: inner.column(),
                reason: format!("field {field}: {}", without_position(&inner)),
            }
        })?;
        if body.dim != body.params.dim {
            return Err(BehaviorError::ModelInvalidField {
                path: file(),
                field: "dim".into(),
                reason: format!("says {} but params.dim is {}", body.dim, body.params.dim),
            });
        }
        Self::with_lyapunov(
            body.params,
            body.preprocessing,
            body.training,
            body.learner,
            body.lyapunov,
        )
        .map_err(|e| match e {
            BehaviorError::InvalidModel { field, reason } => BehaviorError::ModelInvalidField {
                path: file(),
                field: if field == "lyapunov" {
                    field
                } else {
                    format!("params.{field}")
                },
                reason,
            },
            BehaviorError::Unstable {
                component,
                max_sym_eig,
            } => BehaviorError::ModelUnstable {
                path: file(),
                component,
                max_sym_eig,
            },
            other => other,
        })
    }

    /// Loads and validates a model file.
    pub fn load(path: &Path) -> Result<Self, BehaviorError> {
        let bytes = std::fs::read(path).map_err(|source| BehaviorError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let text = std::str::from_utf8(&bytes).map_err(|e| {
            let valid = &bytes[..e.valid_up_to()];
            let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
            let column = valid.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
            BehaviorError::ModelCorrupt {
                path: path.to_path_buf(),
                line,
                column,
                reason: format!(
                    "not UTF-8 text (invalid byte at offset {})",
                    e.valid_up_to()
                ),
            }
        })?;
        Self::from_json(text, path)
    }

    /// Writes the model file (the model is stable by construction of [`Model`]).
    pub fn save(&self, path: &Path) -> Result<(), BehaviorError> {
        std::fs::write(path, self.to_json()).map_err(|source| BehaviorError::Io {
            path: PathBuf::from(path),
            source,
        })
    }
}

/// P checked: d×d, finite, symmetric and positive definite (else V is no Lyapunov function).
fn validated_lyapunov(p: &[f64], d: usize) -> Result<DMatrix<f64>, BehaviorError> {
    let bad = |reason: String| BehaviorError::InvalidModel {
        field: "lyapunov".into(),
        reason,
    };
    if p.len() != d * d {
        return Err(bad(format!("must have {} values, got {}", d * d, p.len())));
    }
    if let Some(j) = p.iter().position(|x| !x.is_finite()) {
        return Err(bad(format!("value {j} is not finite")));
    }
    let m = DMatrix::from_row_slice(d, d, p);
    if (&m - m.transpose()).abs().max() > 1e-9 * m.abs().max().max(1e-300) {
        return Err(bad("is not symmetric".into()));
    }
    if m.clone().cholesky().is_none() {
        return Err(bad("is not positive definite".into()));
    }
    Ok(m)
}

/// max eig(A^kᵀP + PA^k) per component.
fn lyapunov_eigs(params: &SedsParams, p: &DMatrix<f64>) -> Vec<f64> {
    let d = params.dim;
    params
        .components
        .iter()
        .map(|c| {
            if c.a.len() != d * d {
                return f64::NAN;
            }
            let a = DMatrix::from_row_slice(d, d, &c.a);
            SymmetricEigen::new(a.transpose() * p + p * &a)
                .eigenvalues
                .max()
        })
        .collect()
}

/// serde_json's message without its trailing " at line L column C", which the error shows.
fn without_position(e: &serde_json::Error) -> String {
    let message = e.to_string();
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message,
    }
}
