//! `shared-intent import-seds`: a model learned by the SEDS MATLAB toolbox, brought into this
//! project's model format so it can be checked, plotted and run like any other.

use std::path::PathBuf;

use anyhow::Context;

use crate::behavior::seds_import::{import_seds_text, parse_seds_text, ImportOptions};
use crate::behavior::{Model, Preprocessing, TrainingReport};

/// Arguments of `shared-intent import-seds`.
#[derive(Debug, clap::Args)]
pub struct ImportSedsArgs {
    /// The text file written by the toolbox's `export2SEDS_Cpp_lib.m` (or by the SEDS C++
    /// solver's `saveModel`).
    #[arg(long)]
    pub input: PathBuf,
    /// Where to write the model (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Length unit of the file's positions.
    #[arg(long, value_enum, default_value_t = LengthUnit::M)]
    pub unit: LengthUnit,
    /// Length unit of the written model; the pipeline works in metres.
    #[arg(long, value_enum, default_value_t = LengthUnit::M)]
    pub out_unit: LengthUnit,
    /// Largest accepted |b^k| = |μ_ξ̇ − A μ_ξ|, as a fraction of the model's velocity scale.
    #[arg(long, default_value_t = ImportOptions::default().b_tolerance)]
    pub b_tolerance: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LengthUnit {
    M,
    Cm,
    Mm,
}

impl LengthUnit {
    fn metres(self) -> f64 {
        match self {
            Self::M => 1.0,
            Self::Cm => 0.01,
            Self::Mm => 0.001,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Self::M => "m",
            Self::Cm => "cm",
            Self::Mm => "mm",
        }
    }
}

pub fn run(args: ImportSedsArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.b_tolerance.is_finite() && args.b_tolerance > 0.0,
        "--b-tolerance must be a positive number, got {}",
        args.b_tolerance
    );
    let path = args.input.display().to_string();
    let text = std::fs::read_to_string(&args.input).with_context(|| format!("reading {path}"))?;
    let layout = parse_seds_text(&text)
        .with_context(|| format!("{path}: not a readable SEDS model file"))?
        .layout;
    let opts = ImportOptions {
        b_tolerance: args.b_tolerance,
    };
    let imported = import_seds_text(&text, &opts).with_context(|| path.clone())?;
    let scale = args.unit.metres() / args.out_unit.metres();
    let params = imported.params.scaled(scale);
    let max_sym_eig = params.max_sym_eig();
    let k = params.components.len();
    let dim = params.dim;
    let preprocessing = Preprocessing {
        length_unit: args.out_unit.name().into(),
        ..Preprocessing::default()
    };
    let mut warnings = imported.warnings.clone();
    warnings.push(format!(
        "imported from {path} ({}), positions converted {} -> {}",
        layout.name(),
        args.unit.name(),
        args.out_unit.name()
    ));
    let training = TrainingReport {
        objective: "imported".into(),
        components: k,
        max_sym_eig,
        stop: "imported from the SEDS toolbox".into(),
        warnings,
        ..TrainingReport::default()
    };
    let model = Model::new(params, preprocessing, training).with_context(|| {
        format!("{path}: the imported model cannot be used (the toolbox's stability constraint is A^k + A^kᵀ ≺ 0)")
    })?;
    model
        .save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    for w in &imported.warnings {
        eprintln!("warning: {w}");
    }
    eprintln!(
        "imported {path} ({}): d = {dim}, K = {k}, max |b^k| = {:.3e} (tolerance {:.3e}), max eig(A^k + A^kᵀ) = {max_sym_eig:.4} < 0: stable; wrote {} ({})",
        layout.name(),
        imported.max_b,
        imported.b_tolerance,
        args.out.display(),
        args.out_unit.name(),
    );
    Ok(())
}
