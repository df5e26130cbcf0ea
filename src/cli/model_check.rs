//! `shared-intent model-check`: accuracy and stability figures of a model on demonstrations.

use std::path::PathBuf;

use anyhow::Context;

use crate::behavior::preprocess::{parse_range, preprocess};
use crate::behavior::{load_demos, metrics, Model};

/// Arguments of `shared-intent model-check`.
#[derive(Debug, clap::Args)]
pub struct ModelCheckArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Demonstrations to check against (same units as the model).
    #[arg(long)]
    pub demos: PathBuf,
    /// Use only the demonstrations with these indices, inclusive; default all.
    #[arg(long, value_parser = parse_range)]
    pub demos_range: Option<(usize, usize)>,
    /// Keep every N-th sample; default the model's own sub-sampling.
    #[arg(long)]
    pub subsample: Option<usize>,
    /// Print one JSON object on stdout instead of a table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: ModelCheckArgs) -> anyhow::Result<()> {
    let model = Model::load(&args.model).context("loading the model")?;
    let demos = load_demos(&args.demos).context("loading demonstrations")?;
    if demos.dim != model.dim() {
        anyhow::bail!(
            "{} holds {}-D demonstrations but the model {} is {}-D",
            args.demos.display(),
            demos.dim,
            args.model.display(),
            model.dim()
        );
    }
    for w in &demos.warnings {
        eprintln!("warning: {}: {w}", args.demos.display());
    }
    // Prepare the data exactly as the training data was, except for the selection.
    let mut prep = model.preprocessing.clone();
    prep.train_demos = args.demos_range;
    if let Some(s) = args.subsample {
        prep.subsample = s;
    }
    let set =
        preprocess(&demos, &prep).with_context(|| format!("preparing {}", args.demos.display()))?;
    let (m, grid) = metrics::evaluate(model.gmr(), model.lyapunov_max_eig(), &set);
    if args.json {
        let v = serde_json::json!({
            "vrmse": m.vrmse,
            "edot": m.edot,
            "dtwd": m.dtwd,
            // max eig(A^kᵀP + PA^k): for SEDS (P = I) the same as max eig(A^k + A^kᵀ).
            "max_sym_eig": m.max_sym_eig,
            "lyapunov_max_eig": m.max_sym_eig,
            "learner": model.learner.name(),
            "converged_fraction": m.converged_fraction,
            "grid_starts": grid.starts,
            "grid_converged": grid.converged,
            "grid_tolerance": grid.tolerance,
            "grid_horizon_s": grid.horizon,
            "demos": set.demos.len(),
            "samples": set.samples(),
            "components": model.params.components.len(),
            "length_unit": model.preprocessing.length_unit,
        });
        println!("{v}");
    } else {
        let u = &model.preprocessing.length_unit;
        println!(
            "{} demos, {} samples, K = {}, learner {}",
            set.demos.len(),
            set.samples(),
            model.params.components.len(),
            model.learner.name()
        );
        println!("velocity RMSE        {:.4} {u}/s", m.vrmse);
        println!("direction error ė    {:.4}", m.edot);
        println!("DTWD (mean per demo) {:.1} {u}", m.dtwd);
        println!(
            "max eig(AᵀP + PA)    {:.4e} (V = ξᵀPξ{})",
            m.max_sym_eig,
            if model.learner == crate::behavior::Learner::Seds {
                ", P = I"
            } else {
                ", P learned"
            }
        );
        println!(
            "converged fraction   {:.4} ({}/{} grid starts within {:.3} {u} of the target in {:.1} s)",
            m.converged_fraction, grid.converged, grid.starts, grid.tolerance, grid.horizon
        );
    }
    Ok(())
}
