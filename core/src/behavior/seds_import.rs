//! Models from the SEDS MATLAB toolbox (Khansari-Zadeh & Billard, IEEE T-RO 2011).
//!
//! The toolbox hands its models to C++ as a whitespace-separated text file. Two layouts
//! exist and both are read here:
//!
//! - **MATLAB export** (`export2SEDS_Cpp_lib.m`, read by the C++ library's
//!   `GaussianMixture::loadParams`): `2d K`, then the K priors, then the means component by
//!   component (`[μ_ξ; μ_ξ̇]`, 2d values each), then each 2d×2d covariance.
//! - **SEDS C++ solver** (`SEDS::saveModel`): `d K`, the K priors, then the 2d×K mean matrix
//!   row by row, then each covariance.
//!
//! The header tells them apart: the export's first value is 2d ∈ {4, 6}, the solver's is
//! d ∈ {2, 3}. Line breaks carry no meaning to either reader, so none is required here, but
//! every value's line is kept so an error names the line and the field.
//!
//! A SEDS model ties velocity to position: A^k = Σ_ξ̇ξ^k (Σ_ξ^k)⁻¹ and μ_ξ̇^k = A^k μ_ξ^k,
//! so b^k = μ_ξ̇^k − A^k μ_ξ^k = 0 with the target at the origin. A file whose b^k are not
//! zero but agree on one point t (b^k = −A^k t: a model learned with its target at t) is
//! shifted so its target is the origin; any other b^k means the file is not a SEDS model and
//! is refused, since this project's f̂ has no b^k term.

use std::fmt::Write as _;

use nalgebra::{DMatrix, DVector};

use super::params::MAX_COMPONENTS;
use super::params::{Component, SedsParams};

/// Which of the two text layouts a file uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SedsLayout {
    /// `export2SEDS_Cpp_lib.m`: header `2d K`, means component by component.
    MatlabExport,
    /// `SEDS::saveModel`: header `d K`, means as 2d rows of K values.
    SolverSave,
}

impl SedsLayout {
    pub fn name(self) -> &'static str {
        match self {
            Self::MatlabExport => "MATLAB export2SEDS_Cpp_lib",
            Self::SolverSave => "SEDS C++ saveModel",
        }
    }
}

/// Why a SEDS file could not be imported; every variant names where.
#[derive(Debug, thiserror::Error)]
pub enum SedsImportError {
    #[error("line {line}: {field}: expected a number, found {token:?}")]
    NotANumber {
        line: usize,
        field: String,
        token: String,
    },
    #[error("line {line}: {field}: value is not finite")]
    NotFinite { line: usize, field: String },
    #[error("the file ends (line {line}) before {field}; a {layout} file with d = {dim}, K = {components} holds {expected} values, this one {found}")]
    Truncated {
        line: usize,
        field: String,
        layout: &'static str,
        dim: usize,
        components: usize,
        expected: usize,
        found: usize,
    },
    #[error("line {line}: header: {reason}")]
    Header { line: usize, reason: String },
    #[error("line {line}: {count} values after the last covariance; a target would be {dim} values (x, y[, z]), anything else is not part of this format")]
    TrailingValues {
        line: usize,
        count: usize,
        dim: usize,
    },
    #[error("line {line}: {field}: {reason}")]
    BadValue {
        line: usize,
        field: String,
        reason: String,
    },
    #[error("component {component}: b^k = μ_ξ̇ − A μ_ξ = {b:?} is not zero (|b| = {norm:.3e}, tolerance {tolerance:.3e}) and the components do not share one target (fit residual {residual:.3e}); this is not a SEDS model")]
    NotSeds {
        component: usize,
        b: Vec<f64>,
        norm: f64,
        tolerance: f64,
        residual: f64,
    },
}

/// The Gaussian mixture exactly as the file holds it, in joint [ξ; ξ̇] space.
#[derive(Debug, Clone, PartialEq)]
pub struct SedsGmm {
    pub layout: SedsLayout,
    /// Position dimension d.
    pub dim: usize,
    pub priors: Vec<f64>,
    /// Per component, 2d values [μ_ξ; μ_ξ̇].
    pub means: Vec<Vec<f64>>,
    /// Per component, 2d×2d row-major.
    pub covariances: Vec<Vec<f64>>,
    /// Target (attractor) given after the covariances, if the file has one.
    pub target: Option<Vec<f64>>,
    /// 1-based line of the first value of each component's covariance (for messages).
    pub covariance_lines: Vec<usize>,
    /// 1-based line of each prior.
    pub prior_lines: Vec<usize>,
}

/// How strict the conversion is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImportOptions {
    /// |b^k| must be below this fraction of the velocity scale (the largest velocity standard
    /// deviation √Σ_ξ̇ξ̇ of any component). The exporter may print only 6 decimals, so this
    /// cannot be much tighter than 1e-3.
    pub b_tolerance: f64,
}

impl Default for ImportOptions {
    fn default() -> Self {
        Self { b_tolerance: 1e-3 }
    }
}

/// The converted model and what the conversion found.
#[derive(Debug, Clone, PartialEq)]
pub struct SedsImport {
    pub params: SedsParams,
    /// The target the model was learned around, subtracted from μ_ξ (origin: `None`).
    pub target: Option<Vec<f64>>,
    /// Largest |b^k| after the shift, and the tolerance it was checked against.
    pub max_b: f64,
    pub b_tolerance: f64,
    pub warnings: Vec<String>,
}

struct Token<'a> {
    line: usize,
    text: &'a str,
}

fn tokens(text: &str) -> Vec<Token<'_>> {
    text.lines()
        .enumerate()
        .flat_map(|(i, l)| {
            // MATLAB's dlmwrite may use ',' when asked; both readers only split on space.
            l.split(|c: char| c.is_whitespace() || c == ',')
                .filter(|t| !t.is_empty())
                .map(move |t| Token {
                    line: i + 1,
                    text: t,
                })
        })
        .collect()
}

fn number(tok: &Token<'_>, field: impl Fn() -> String) -> Result<f64, SedsImportError> {
    let v: f64 = tok.text.parse().map_err(|_| SedsImportError::NotANumber {
        line: tok.line,
        field: field(),
        token: tok.text.to_string(),
    })?;
    if !v.is_finite() {
        return Err(SedsImportError::NotFinite {
            line: tok.line,
            field: field(),
        });
    }
    Ok(v)
}

fn count_value(tok: &Token<'_>, name: &str) -> Result<usize, SedsImportError> {
    let v = number(tok, || format!("header {name}"))?;
    if v.fract() != 0.0 || v < 1.0 {
        return Err(SedsImportError::Header {
            line: tok.line,
            reason: format!("{name} must be a positive integer, got {}", tok.text),
        });
    }
    Ok(v as usize)
}

/// Reads a SEDS text file (either layout) without interpreting it.
pub fn parse_seds_text(text: &str) -> Result<SedsGmm, SedsImportError> {
    let toks = tokens(text);
    let last_line = text.lines().count().max(1);
    let (Some(h0), Some(h1)) = (toks.first(), toks.get(1)) else {
        return Err(SedsImportError::Header {
            line: toks.first().map_or(1, |t| t.line),
            reason: "expected two integers, the dimension and the number of components K".into(),
        });
    };
    let first = count_value(h0, "dimension")?;
    let k = count_value(h1, "K")?;
    let (layout, d) = match first {
        4 | 6 => (SedsLayout::MatlabExport, first / 2),
        2 | 3 => (SedsLayout::SolverSave, first),
        _ => {
            return Err(SedsImportError::Header {
                line: h0.line,
                reason: format!(
                    "dimension {first} is neither 2d ∈ {{4, 6}} (MATLAB export) nor d ∈ {{2, 3}} (SEDS solver); only 2-D and 3-D models are supported"
                ),
            })
        }
    };
    if k > MAX_COMPONENTS {
        return Err(SedsImportError::Header {
            line: h1.line,
            reason: format!("K = {k} components; at most {MAX_COMPONENTS} are supported"),
        });
    }
    let n = 2 * d;
    let expected = 2 + k + k * n + k * n * n;
    let mut pos = 2usize;
    let mut take = |field: &dyn Fn() -> String| -> Result<(f64, usize), SedsImportError> {
        let tok = toks.get(pos).ok_or_else(|| SedsImportError::Truncated {
            line: last_line,
            field: field(),
            layout: layout.name(),
            dim: d,
            components: k,
            expected,
            found: toks.len(),
        })?;
        pos += 1;
        Ok((number(tok, field)?, tok.line))
    };
    let axis = |j: usize| -> String {
        let names = ["x", "y", "z"];
        if j < d {
            names[j].to_string()
        } else {
            format!("d{}", names[j - d])
        }
    };
    let mut priors = Vec::with_capacity(k);
    let mut prior_lines = Vec::with_capacity(k);
    for c in 0..k {
        let (v, line) = take(&|| format!("Priors[{c}]"))?;
        priors.push(v);
        prior_lines.push(line);
    }
    let mut means = vec![vec![0.0; n]; k];
    match layout {
        SedsLayout::MatlabExport => {
            for (c, m) in means.iter_mut().enumerate() {
                for (j, v) in m.iter_mut().enumerate() {
                    *v = take(&|| format!("Mu[{c}].{}", axis(j)))?.0;
                }
            }
        }
        SedsLayout::SolverSave => {
            for j in 0..n {
                for (c, m) in means.iter_mut().enumerate() {
                    m[j] = take(&|| format!("Mu[{c}].{}", axis(j)))?.0;
                }
            }
        }
    }
    let mut covariances = Vec::with_capacity(k);
    let mut covariance_lines = Vec::with_capacity(k);
    for c in 0..k {
        let mut s = vec![0.0; n * n];
        for (idx, v) in s.iter_mut().enumerate() {
            let (val, line) = take(&|| format!("Sigma[{c}]({},{})", axis(idx / n), axis(idx % n)))?;
            if idx == 0 {
                covariance_lines.push(line);
            }
            *v = val;
        }
        covariances.push(s);
    }
    let rest = &toks[pos..];
    let target = match rest.len() {
        0 => None,
        r if r == d => {
            let mut t = Vec::with_capacity(d);
            for (j, tok) in rest.iter().enumerate() {
                t.push(number(tok, || format!("target.{}", axis(j)))?);
            }
            Some(t)
        }
        r => {
            return Err(SedsImportError::TrailingValues {
                line: rest[0].line,
                count: r,
                dim: d,
            })
        }
    };
    Ok(SedsGmm {
        layout,
        dim: d,
        priors,
        means,
        covariances,
        target,
        covariance_lines,
        prior_lines,
    })
}

/// Converts the joint GMM to this project's θ = {π, μ_ξ, Σ_ξ, A} with the target at the
/// origin, checking b^k = 0. Stability is not judged here: [`super::Model::new`] does that.
pub fn convert(gmm: &SedsGmm, opts: &ImportOptions) -> Result<SedsImport, SedsImportError> {
    let d = gmm.dim;
    let n = 2 * d;
    let k = gmm.priors.len();
    let mut warnings = Vec::new();
    let line_of = |c: usize| gmm.covariance_lines.get(c).copied().unwrap_or(0);

    let sum: f64 = gmm.priors.iter().sum();
    if let Some(c) = gmm.priors.iter().position(|p| *p <= 0.0) {
        return Err(SedsImportError::BadValue {
            line: gmm.prior_lines.get(c).copied().unwrap_or(0),
            field: format!("Priors[{c}]"),
            reason: format!("must be positive, got {}", gmm.priors[c]),
        });
    }
    if (sum - 1.0).abs() > 1e-3 {
        warnings.push(format!(
            "priors sum to {sum}, not 1; normalised (GMR only uses their ratios)"
        ));
    }

    let mut a_list = Vec::with_capacity(k);
    let mut b_list = Vec::with_capacity(k);
    let mut vel_scale: f64 = 0.0;
    for c in 0..k {
        let s = DMatrix::from_row_slice(n, n, &gmm.covariances[c]);
        let asym = (&s - s.transpose()).abs().max();
        if asym > 1e-6 * s.abs().max().max(f64::MIN_POSITIVE) {
            return Err(SedsImportError::BadValue {
                line: line_of(c),
                field: format!("Sigma[{c}]"),
                reason: format!("is not symmetric (largest |Σ − Σᵀ| = {asym:.3e})"),
            });
        }
        let s = (&s + s.transpose()) * 0.5;
        let sx = s.view((0, 0), (d, d)).into_owned();
        let svx = s.view((d, 0), (d, d)).into_owned();
        let sx_inv = sx
            .clone()
            .cholesky()
            .ok_or_else(|| SedsImportError::BadValue {
                line: line_of(c),
                field: format!("Sigma[{c}] position block Σ_ξ"),
                reason: "is not positive definite".into(),
            })?
            .inverse();
        let a = &svx * sx_inv;
        let mu = DVector::from_column_slice(&gmm.means[c]);
        let mx = mu.rows(0, d).into_owned();
        let mv = mu.rows(d, d).into_owned();
        b_list.push(&mv - &a * &mx);
        a_list.push(a);
        for j in d..n {
            vel_scale = vel_scale.max(s[(j, j)].max(0.0).sqrt());
        }
    }
    let tolerance = opts.b_tolerance * vel_scale.max(f64::MIN_POSITIVE);

    // The target: given in the file, or fitted from the b^k when they are not zero.
    let norm_max = |bs: &[DVector<f64>]| bs.iter().map(|b| b.norm()).fold(0.0, f64::max);
    let target: Option<DVector<f64>> = if let Some(t) = &gmm.target {
        Some(DVector::from_column_slice(t))
    } else if norm_max(&b_list) > tolerance {
        // Least squares over the stacked A^k t = −b^k.
        let mut m = DMatrix::zeros(k * d, d);
        let mut rhs = DVector::zeros(k * d);
        for c in 0..k {
            m.view_mut((c * d, 0), (d, d)).copy_from(&a_list[c]);
            rhs.rows_mut(c * d, d).copy_from(&(-&b_list[c]));
        }
        m.svd(true, true).solve(&rhs, 1e-12).ok()
    } else {
        None
    };
    let residual_b: Vec<DVector<f64>> = match &target {
        Some(t) => b_list.iter().zip(&a_list).map(|(b, a)| b + a * t).collect(),
        None => b_list.clone(),
    };
    let max_b = norm_max(&residual_b);
    if max_b > tolerance {
        let (c, b) = residual_b
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.norm().total_cmp(&y.1.norm()))
            .map(|(c, b)| (c, b.clone()))
            .unwrap_or((0, DVector::zeros(d)));
        let original = &b_list[c];
        return Err(SedsImportError::NotSeds {
            component: c,
            b: original.iter().copied().collect(),
            norm: original.norm(),
            tolerance,
            residual: b.norm(),
        });
    }
    if let Some(t) = &target {
        warnings.push(format!(
            "the model's target is at {:?} in the file's frame; shifted to the origin",
            t.as_slice()
        ));
    }

    let components = (0..k)
        .map(|c| {
            let mu = &gmm.means[c];
            let mu_x: Vec<f64> = (0..d)
                .map(|j| mu[j] - target.as_ref().map_or(0.0, |t| t[j]))
                .collect();
            let mut sigma_x = Vec::with_capacity(d * d);
            for i in 0..d {
                for j in 0..d {
                    let (a, b) = (gmm.covariances[c][i * n + j], gmm.covariances[c][j * n + i]);
                    sigma_x.push(0.5 * (a + b));
                }
            }
            let a = &a_list[c];
            let a_row_major = (0..d)
                .flat_map(|i| (0..d).map(move |j| a[(i, j)]))
                .collect();
            Component {
                prior: gmm.priors[c] / sum,
                mu_x,
                sigma_x,
                a: a_row_major,
            }
        })
        .collect();
    Ok(SedsImport {
        params: SedsParams { dim: d, components },
        target: target.map(|t| t.iter().copied().collect()),
        max_b,
        b_tolerance: tolerance,
        warnings,
    })
}

/// Parses and converts in one go.
pub fn import_seds_text(text: &str, opts: &ImportOptions) -> Result<SedsImport, SedsImportError> {
    convert(&parse_seds_text(text)?, opts)
}

/// Writes `params` in the MATLAB export layout, so a model learned here can be loaded by the
/// SEDS C++ library (and round-tripped in tests). The joint covariance is completed the way
/// SEDS defines it: Σ_ξ̇ξ = A Σ_ξ, and Σ_ξ̇ξ̇ = A Σ_ξ Aᵀ + `velocity_noise`·I (GMR never reads
/// Σ_ξ̇ξ̇; a positive `velocity_noise` keeps the joint matrix positive definite).
pub fn write_seds_text(params: &SedsParams, velocity_noise: f64) -> String {
    let d = params.dim;
    let n = 2 * d;
    let mut out = String::new();
    let _ = writeln!(out, "{} {}", n, params.components.len());
    let priors: Vec<String> = params
        .components
        .iter()
        .map(|c| format!("{:.17e}", c.prior))
        .collect();
    let _ = writeln!(out, "{}", priors.join(" "));
    let mut mu_line = Vec::new();
    let mut sigmas = Vec::new();
    for c in &params.components {
        let a = DMatrix::from_row_slice(d, d, &c.a);
        let sx = DMatrix::from_row_slice(d, d, &c.sigma_x);
        let mx = DVector::from_column_slice(&c.mu_x);
        let mv = &a * &mx;
        mu_line.extend(mx.iter().chain(mv.iter()).map(|v| format!("{v:.17e}")));
        let svx = &a * &sx;
        let svv = &svx * a.transpose() + DMatrix::identity(d, d) * velocity_noise;
        let mut full = DMatrix::zeros(n, n);
        full.view_mut((0, 0), (d, d)).copy_from(&sx);
        full.view_mut((d, 0), (d, d)).copy_from(&svx);
        full.view_mut((0, d), (d, d)).copy_from(&svx.transpose());
        full.view_mut((d, d), (d, d)).copy_from(&svv);
        // Column-major like MATLAB's reshape; the matrix is symmetric so either order reads back.
        let vals: Vec<String> = full.iter().map(|v| format!("{v:.17e}")).collect();
        sigmas.push(vals.join(" "));
    }
    let _ = writeln!(out, "{}", mu_line.join(" "));
    for s in sigmas {
        let _ = writeln!(out, "{s}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{Gmr, Model, Preprocessing, TrainingReport};
    use glam::DVec3;

    fn model_2d() -> SedsParams {
        SedsParams {
            dim: 2,
            components: vec![
                Component {
                    prior: 0.4,
                    mu_x: vec![-120.0, 40.0],
                    sigma_x: vec![900.0, 120.0, 120.0, 400.0],
                    a: vec![-2.0, 0.7, -0.9, -1.5],
                },
                Component {
                    prior: 0.6,
                    mu_x: vec![-30.0, -10.0],
                    sigma_x: vec![300.0, -50.0, -50.0, 250.0],
                    a: vec![-1.0, -0.2, 0.3, -2.5],
                },
            ],
        }
    }

    fn model_3d() -> SedsParams {
        SedsParams {
            dim: 3,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.1, -0.2, 0.05],
                sigma_x: vec![0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.01],
                a: vec![-1.0, 0.2, 0.0, -0.2, -1.5, 0.1, 0.0, -0.1, -2.0],
            }],
        }
    }

    fn same_field(a: &SedsParams, b: &SedsParams, scale: f64) {
        let (ga, gb) = (Gmr::new(a).unwrap(), Gmr::new(b).unwrap());
        for i in 0..50 {
            let t = i as f64 * 0.37;
            let p = DVec3::new(t.sin(), (1.3 * t).cos(), (0.7 * t).sin()) * scale;
            let (va, vb) = (ga.velocity(p), gb.velocity(p));
            assert!(
                (va - vb).length() <= 1e-9 * va.length().max(1e-12),
                "{p}: {va} vs {vb}"
            );
        }
    }

    #[test]
    fn round_trip_through_the_export_layout_keeps_the_field() {
        for (p, scale) in [(model_2d(), 150.0), (model_3d(), 0.3)] {
            let text = write_seds_text(&p, 1e-6 * scale * scale);
            let imported = import_seds_text(&text, &ImportOptions::default()).unwrap();
            assert_eq!(imported.target, None);
            assert!(imported.max_b <= imported.b_tolerance);
            same_field(&p, &imported.params, scale);
            Model::new(
                imported.params,
                Preprocessing::default(),
                TrainingReport::default(),
            )
            .unwrap();
        }
    }

    #[test]
    fn solver_layout_reads_means_row_by_row() {
        let p = model_2d();
        let gmm = parse_seds_text(&write_seds_text(&p, 1.0)).unwrap();
        // Re-write in SEDS::saveModel's layout: d, K, priors, Mu as 2d rows of K values.
        let mut text = format!("{}\n{}\n\n", 2, 2);
        text += &gmm
            .priors
            .iter()
            .map(|v| format!("{v} "))
            .collect::<String>();
        text += "\n\n";
        for j in 0..4 {
            for m in &gmm.means {
                text += &format!("{:e} ", m[j]);
            }
            text += "\n";
        }
        for s in &gmm.covariances {
            for row in s.chunks(4) {
                text += &row.iter().map(|v| format!("{v:e} ")).collect::<String>();
                text += "\n";
            }
            text += "\n";
        }
        let back = parse_seds_text(&text).unwrap();
        assert_eq!(back.layout, SedsLayout::SolverSave);
        assert_eq!(back.means, gmm.means);
        same_field(
            &p,
            &convert(&back, &ImportOptions::default()).unwrap().params,
            150.0,
        );
    }

    /// A model learned with its target at t (μ in world coordinates, b^k = −A^k t) comes back
    /// with its target at the origin, whether t is in the file or only implied by the b^k.
    #[test]
    fn target_offset_is_found_and_removed() {
        let p = model_2d();
        let t = [35.0, -80.0];
        let mut gmm = parse_seds_text(&write_seds_text(&p, 1.0)).unwrap();
        for m in &mut gmm.means {
            m[0] += t[0];
            m[1] += t[1];
        }
        let implied = convert(&gmm, &ImportOptions::default()).unwrap();
        let found = implied.target.clone().unwrap();
        assert!((found[0] - t[0]).abs() < 1e-9 && (found[1] - t[1]).abs() < 1e-9);
        same_field(&p, &implied.params, 150.0);
        gmm.target = Some(t.to_vec());
        same_field(
            &p,
            &convert(&gmm, &ImportOptions::default()).unwrap().params,
            150.0,
        );

        let mut text = write_seds_text(&p, 1.0);
        text += "0 0\n";
        assert_eq!(parse_seds_text(&text).unwrap().target, Some(vec![0.0, 0.0]));
    }

    #[test]
    fn inconsistent_b_is_not_seds() {
        let mut gmm = parse_seds_text(&write_seds_text(&model_2d(), 1.0)).unwrap();
        gmm.means[0][2] += 50.0; // μ_ξ̇ of component 0 no longer A μ_ξ
        gmm.means[1][3] -= 20.0;
        let e = convert(&gmm, &ImportOptions::default()).unwrap_err();
        assert!(matches!(e, SedsImportError::NotSeds { .. }), "{e}");
    }

    #[test]
    fn unstable_import_is_refused_by_the_model() {
        let mut p = model_2d();
        p.components[1].a = vec![0.5, 0.0, 0.0, -1.0];
        let imported =
            import_seds_text(&write_seds_text(&p, 1.0), &ImportOptions::default()).unwrap();
        assert!(Model::new(
            imported.params,
            Preprocessing::default(),
            TrainingReport::default()
        )
        .is_err());
    }

    #[test]
    fn malformed_files_name_line_and_field() {
        let good = write_seds_text(&model_2d(), 1.0);
        let lines: Vec<&str> = good.lines().collect();

        let bad_number = good.replacen(lines[2].split(' ').nth(3).unwrap(), "1.2.3", 1);
        let e = parse_seds_text(&bad_number).unwrap_err().to_string();
        assert!(
            e.contains("line 3") && e.contains("Mu[0].dy") && e.contains("1.2.3"),
            "{e}"
        );

        let truncated = lines[..4].join("\n");
        let e = parse_seds_text(&truncated).unwrap_err().to_string();
        assert!(
            e.contains("Sigma[1](x,x)") && e.contains("holds 44 values"),
            "{e}"
        );

        let e = parse_seds_text(&format!("{good}1 2 3\n"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 6") && e.contains("3 values"), "{e}");

        let e = parse_seds_text("5 2\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("dimension 5"), "{e}");
        let e = parse_seds_text("4 2.5\n").unwrap_err().to_string();
        assert!(e.contains("K must be a positive integer"), "{e}");
        let e = parse_seds_text("").unwrap_err().to_string();
        assert!(e.contains("header"), "{e}");
        let e = parse_seds_text(&good.replacen("4 2", "4 99", 1))
            .unwrap_err()
            .to_string();
        assert!(e.contains("K = 99"), "{e}");

        let inf = good.replacen(lines[1].split(' ').next().unwrap(), "inf", 1);
        let e = parse_seds_text(&inf).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("Priors[0]"), "{e}");

        let neg = good.replacen(lines[1].split(' ').nth(1).unwrap(), "-0.6", 1);
        let e = import_seds_text(&neg, &ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2: Priors[1]: must be positive"), "{e}");

        let mut gmm = parse_seds_text(&good).unwrap();
        gmm.covariances[1][1] += 5.0; // break symmetry
        let e = convert(&gmm, &ImportOptions::default())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 5") && e.contains("Sigma[1]") && e.contains("symmetric"),
            "{e}"
        );
    }

    #[test]
    fn crlf_and_six_decimal_files_import() {
        // What MATLAB writes with 'newline','pc' and precision '%.6f'.
        let p = model_3d();
        let text = write_seds_text(&p, 1e-4);
        let rounded: String = text
            .lines()
            .enumerate()
            .map(|(i, l)| {
                let vals: Vec<String> = l
                    .split(' ')
                    .map(|t| {
                        if i == 0 {
                            t.to_string()
                        } else {
                            format!("{:.6}", t.parse::<f64>().unwrap())
                        }
                    })
                    .collect();
                vals.join(" ") + "\r\n"
            })
            .collect();
        let imported = import_seds_text(&rounded, &ImportOptions::default()).unwrap();
        let g = Gmr::new(&imported.params).unwrap();
        let v = g.velocity(DVec3::new(0.1, 0.1, 0.1));
        let v0 = Gmr::new(&p).unwrap().velocity(DVec3::new(0.1, 0.1, 0.1));
        assert!((v - v0).length() < 0.05 * v0.length(), "{v} vs {v0}");
    }
}
