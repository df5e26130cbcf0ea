//! Every predictor on models from both learners: the LASA intent benchmark (3 goals, 50 Hz,
//! test demos 4-6 of each shape, models from demos 0-3) for SEDS and LPV-DS models side by
//! side (the paper's scenarios, whose models SEDS learns, are `intent_study`'s).
//!
//! Held out: the paper's predictors have no setting chosen on these figures (N = 12,
//! ε = 0.01, SPD horizon 10; the fusion adds none), and the LPV-DS learner runs with its
//! defaults, which were chosen on the learner's own benchmark (`lasa_learners`, motion
//! error over all shapes), never on prediction accuracy. The likelihood predictor's settings
//! (κ, R, and its form: the product with a cap L or gate, or the mixture with κ_in fitted to
//! the model or fixed) are chosen here by
//! leave-shapes-out cross-validation (the folds of `lasa_learners`): every candidate runs
//! on every case, and each shape is reported with the candidate whose mean accuracy over
//! the *other* folds' shapes, models of both learners, is best. Its column is therefore a
//! held-out figure too; the shipped default is the candidate chosen on all shapes.
//!
//! `cargo run --release -p shared-intent-bench --bin intent_learners [-- --folds 3]`

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent::behavior::Learner;
use shared_intent::eval::evaluate::EvalOptions;
use shared_intent::eval::lasa::{self, LasaOptions, LasaReport};
use shared_intent::intent::{LikelihoodConfig, Method, PredictorConfig};
use shared_intent_bench::cpu;
use shared_intent_bench::folds::{choose_on, choose_per_fold, fold_of};
use shared_intent_bench::likelihood_form::{cap_and_gate, mixture_name};

#[derive(Debug, Parser)]
#[command(about = "Every predictor on SEDS and LPV-DS models: the LASA intent benchmark")]
struct Args {
    /// Directory of LASA CSV files; default: the first `shared/datasets/lasa` above the repository.
    #[arg(long)]
    lasa: Option<PathBuf>,
    /// Only shapes whose name contains one of these (comma-separated; the quick run uses a few).
    #[arg(long)]
    only: Option<String>,
    /// Largest K for BIC in the LASA models (the intent benchmark's protocol).
    #[arg(long, default_value_t = shared_intent::eval::lasa::INTENT_PROTOCOL_MAX_COMPONENTS)]
    k_max: usize,
    /// Number of shape folds of the cross-validation (shape i in fold i mod folds).
    #[arg(long, default_value_t = 3)]
    folds: usize,
    /// Candidate concentrations κ of the likelihood predictor's direction term.
    #[arg(long, value_delimiter = ',', default_values_t = vec![0.0, 1.0, 2.0, 4.0, 8.0, 16.0])]
    concentration: Vec<f64>,
    /// Candidate outlier radii R (Mahalanobis) of its position term.
    #[arg(long, value_delimiter = ',', default_values_t = vec![2.0, 3.0, 4.0, 6.0, 8.0])]
    outlier_radius: Vec<f64>,
    /// Candidate caps L (nats) on one observation's position evidence; `inf` = unbounded.
    #[arg(long, value_delimiter = ',', default_values_t = vec![f64::INFINITY, 4.0, 2.0, 1.0, 0.5])]
    evidence_cap: Vec<f64>,
    /// Candidate gates of the position evidence by the direction's agreement.
    #[arg(long, value_delimiter = ',', default_values_t = vec![false, true])]
    gate_position: Vec<bool>,
    /// Candidate inside concentrations κ_in of the two-component mixture (each with every
    /// R and every κ below it as the outside concentration); empty: no mixture candidates.
    #[arg(long, value_delimiter = ',', default_values_t = vec![8.0, 16.0, 32.0, 64.0])]
    inside_concentration: Vec<f64>,
    /// How many of the best candidates a table for reading lists (0: no table, as in
    /// BENCHMARKS.md, which stays short).
    #[arg(long, default_value_t = 0)]
    candidates_shown: usize,
}

/// The methods with fixed settings; the likelihood predictor is reported with its
/// cross-validated setting instead (`Method::ALL` less it).
const METHODS: [Method; 5] = [
    Method::Amnesic,
    Method::Memory,
    Method::Spd,
    Method::Sdd,
    Method::Fusion,
];
const PREDICTORS: [Method; 3] = [Method::Spd, Method::Sdd, Method::Fusion];
/// The column of the cross-validated likelihood predictor.
const HELD_OUT: &str = "likelihood (CV)";

fn find_lasa() -> Option<PathBuf> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?;
    repo.ancestors()
        .skip(1)
        .map(|a| a.join("shared/datasets/lasa"))
        .find(|p| p.is_dir())
}

fn pct(v: Option<f64>) -> String {
    v.map_or("–".into(), |v| format!("{:.1} %", 100.0 * v))
}

fn shape_mean(rep: &LasaReport, shape: &str, m: Method) -> Option<f64> {
    let v: Vec<f64> = rep
        .cases
        .iter()
        .filter(|c| c.shape == shape)
        .filter_map(|c| c.accuracy.iter().find(|a| a.0 == m).map(|a| a.1))
        .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// Mean accuracy of variant `v` on a shape's cases.
fn variant_mean(rep: &LasaReport, shape: &str, v: usize) -> Option<f64> {
    let a: Vec<f64> = rep
        .cases
        .iter()
        .filter(|c| c.shape == shape)
        .filter_map(|c| c.variants.get(v).copied())
        .collect();
    (!a.is_empty()).then(|| a.iter().sum::<f64>() / a.len() as f64)
}

/// A candidate as the fold choices name it.
fn describe(l: &LikelihoodConfig) -> String {
    mixture_name(l).unwrap_or_else(|| {
        format!(
            "κ = {}, R = {}, {}",
            l.concentration,
            l.outlier_radius,
            cap_and_gate(l)
        )
    })
}

fn mean(v: &[f64]) -> Option<f64> {
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    if args.concentration.is_empty()
        || args.outlier_radius.is_empty()
        || args.evidence_cap.is_empty()
    {
        bail!(
            "--concentration, --outlier-radius and --evidence-cap need at least one candidate each"
        );
    }
    // Candidates, simplest first (ties go to the earlier one): ungated, uncapped first,
    // then κ ascending, then R.
    let mut candidates = Vec::new();
    let mut add = |likelihood: LikelihoodConfig| -> anyhow::Result<()> {
        let config = PredictorConfig {
            likelihood,
            ..Default::default()
        };
        config
            .validate()
            .with_context(|| format!("candidate {}", describe(&likelihood)))?;
        candidates.push((Method::Likelihood, config));
        Ok(())
    };
    for (&gate_position, &cap) in args
        .gate_position
        .iter()
        .flat_map(|g| args.evidence_cap.iter().map(move |c| (g, c)))
    {
        let evidence_cap = cap.is_finite().then_some(cap);
        for &concentration in &args.concentration {
            for &outlier_radius in &args.outlier_radius {
                add(LikelihoodConfig {
                    concentration,
                    outlier_radius,
                    evidence_cap,
                    gate_position,
                    inside_concentration: None,
                    inside_from_model: false,
                    ..Default::default()
                })?;
            }
        }
    }
    // Then the mixtures: κ_in fitted to each model's training directions, and fixed ones
    // sharper inside than outside (κ_in = κ is the product form above).
    for &concentration in &args.concentration {
        for &outlier_radius in &args.outlier_radius {
            add(LikelihoodConfig {
                concentration,
                outlier_radius,
                inside_from_model: true,
                ..Default::default()
            })?;
        }
    }
    for &inside in &args.inside_concentration {
        for &concentration in args.concentration.iter().filter(|&&k| k < inside) {
            for &outlier_radius in &args.outlier_radius {
                add(LikelihoodConfig {
                    concentration,
                    outlier_radius,
                    inside_concentration: Some(inside),
                    ..Default::default()
                })?;
            }
        }
    }
    let describe = |c: usize| describe(&candidates[c].1.likelihood);
    let Some(dir) = args.lasa.clone().or_else(find_lasa) else {
        bail!(
            "no LASA data: pass --lasa DIR (looked for shared/datasets/lasa above the repository)"
        );
    };
    let load_before = cpu::load_average();
    let steal_before = cpu::steal_ticks();
    let t0 = Instant::now();
    let mut md = String::new();
    let mut reports = Vec::new();
    for learner in [Learner::Seds, Learner::Lpv] {
        let opts = LasaOptions {
            eval: EvalOptions {
                methods: METHODS.to_vec(),
                ..Default::default()
            },
            max_components: args.k_max,
            learner,
            only: args.only.clone(),
            variants: candidates.clone(),
            ..Default::default()
        };
        let rep = lasa::run(&dir, &opts)
            .with_context(|| format!("LASA intent benchmark with {} models", learner.name()))?;
        eprintln!("LASA with {} models done", learner.name());
        reports.push((learner, rep));
    }
    writeln!(md, "LASA intent benchmark: {} single-pattern shapes, models from demos 0-3 (every 2nd sample, K by BIC ≤ {}), 3 test cases per shape (demos 4-6 at 50 Hz) among 3 goals; accuracy = share of samples from the N-th on whose most probable goal is the true one.\n", reports[0].1.shapes.len(), args.k_max)?;
    let shapes: Vec<String> = reports[0].1.shapes.iter().map(|s| s.0.clone()).collect();
    // Cross-validation: score[c][s] = 1 − accuracy of candidate c on shape s, averaged
    // over both learners' models (NaN when a case is missing, which makes it inadmissible).
    let score: Vec<Vec<f64>> = (0..candidates.len())
        .map(|c| {
            shapes
                .iter()
                .map(|s| {
                    let a: Vec<f64> = reports
                        .iter()
                        .map(|(_, rep)| variant_mean(rep, s, c).unwrap_or(f64::NAN))
                        .collect();
                    1.0 - mean(&a).unwrap_or(f64::NAN)
                })
                .collect()
        })
        .collect();
    let chosen = choose_per_fold(&score, shapes.len(), args.folds);
    let all: Vec<usize> = (0..shapes.len()).collect();
    let everywhere = choose_on(&score, &all);
    // The held-out figure of shape s: its fold's choice (None: no admissible candidate).
    let held_out = |rep: &LasaReport, s: usize| {
        chosen[fold_of(s, args.folds)].and_then(|c| variant_mean(rep, &shapes[s], c))
    };
    write!(md, "| shape | fold |")?;
    for (learner, _) in &reports {
        for m in METHODS {
            write!(md, " {} {m} |", learner.name())?;
        }
        write!(md, " {} {HELD_OUT} |", learner.name())?;
    }
    writeln!(md)?;
    writeln!(
        md,
        "|{}",
        " --- |".repeat(2 + (METHODS.len() + 1) * reports.len())
    )?;
    for (i, shape) in shapes.iter().enumerate() {
        write!(md, "| {shape} | {} |", fold_of(i, args.folds))?;
        for (_, rep) in &reports {
            for m in METHODS {
                write!(md, " {} |", pct(shape_mean(rep, shape, m)))?;
            }
            write!(md, " {} |", pct(held_out(rep, i)))?;
        }
        writeln!(md)?;
    }
    write!(md, "| **mean** | |")?;
    let mut held_means = Vec::new();
    for (_, rep) in &reports {
        for m in METHODS {
            write!(md, " **{}** |", pct(rep.mean(m)))?;
        }
        let per_shape: Vec<f64> = (0..shapes.len()).filter_map(|s| held_out(rep, s)).collect();
        let complete = per_shape.len() == shapes.len();
        let m = mean(&per_shape).filter(|_| complete);
        held_means.push(m);
        write!(md, " **{}** |", pct(m))?;
    }
    writeln!(md, "\n")?;
    writeln!(
        md,
        "Likelihood predictor, leave-shapes-out cross-validation: {} candidates (κ ∈ {:?} × R ∈ {:?} × L ∈ {:?} × gated ∈ {:?}, and the mixture of inside and outside components with κ_in fitted to the model or κ_in ∈ {:?} × every κ below it, × R), {} folds (shape i in fold i mod {}); each fold's setting is the candidate with the best mean accuracy over the other folds' shapes (models of both learners):\n",
        candidates.len(),
        args.concentration,
        args.outlier_radius,
        args.evidence_cap,
        args.gate_position,
        args.inside_concentration,
        args.folds,
        args.folds
    )?;
    for (f, c) in chosen.iter().enumerate() {
        let names: Vec<&str> = shapes
            .iter()
            .enumerate()
            .filter(|(s, _)| fold_of(*s, args.folds) == f)
            .map(|(_, n)| n.as_str())
            .collect();
        writeln!(
            md,
            "- fold {f} ({}): {}",
            names.join(", "),
            c.map_or("no admissible candidate".into(), describe)
        )?;
    }
    writeln!(
        md,
        "- chosen on all shapes (the shipped default, not a held-out figure): {}\n",
        everywhere.map_or("none".into(), describe)
    )?;
    writeln!(
        md,
        "| models | predictor | mean over shapes | worst shape |"
    )?;
    writeln!(md, "| --- | --- | --- | --- |")?;
    for ((learner, rep), held) in reports.iter().zip(&held_means) {
        let worst = (0..shapes.len())
            .filter_map(|s| held_out(rep, s).map(|v| (v, &shapes[s])))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        writeln!(
            md,
            "| {} | {HELD_OUT}, held out | {} | {} |",
            learner.name(),
            pct(*held),
            worst.map_or("–".into(), |(v, s)| format!("{} ({s})", pct(Some(v))))
        )?;
        for m in PREDICTORS {
            let worst = shapes
                .iter()
                .filter_map(|s| shape_mean(rep, s, m).map(|v| (v, s)))
                .min_by(|a, b| a.0.total_cmp(&b.0));
            writeln!(
                md,
                "| {} | {m} | {} | {} |",
                learner.name(),
                pct(rep.mean(m)),
                worst.map_or("–".into(), |(v, s)| format!("{} ({s})", pct(Some(v))))
            )?;
        }
    }

    // The candidates in the order of their all-shape score (the criterion of the
    // cross-validation), best first; only the best few are printed, to keep the document
    // readable: the grid is a few hundred candidates.
    let all_shape_score = |c: usize| mean(&score[c]).unwrap_or(f64::NAN);
    let mut ranked: Vec<usize> = (0..candidates.len()).collect();
    ranked.sort_by(|a, b| all_shape_score(*a).total_cmp(&all_shape_score(*b)));
    ranked.truncate(args.candidates_shown);
    if !ranked.is_empty() {
        writeln!(
            md,
            "\nThe {} best of the {} likelihood candidates by their mean over all {} shapes (for reading only; no held-out figure above saw its own fold):\n",
            ranked.len(),
            candidates.len(),
            shapes.len()
        )?;
        write!(md, "| candidate |")?;
        for (learner, _) in &reports {
            write!(md, " {0} mean | {0} worst shape |", learner.name())?;
        }
        writeln!(md)?;
        writeln!(md, "|{}", " --- |".repeat(1 + 2 * reports.len()))?;
        for &c in &ranked {
            write!(md, "| {} |", describe(c))?;
            for (_, rep) in &reports {
                let per: Vec<f64> = shapes
                    .iter()
                    .filter_map(|s| variant_mean(rep, s, c))
                    .collect();
                let worst = per.iter().copied().fold(f64::INFINITY, f64::min);
                write!(
                    md,
                    " {} | {} |",
                    pct(mean(&per)),
                    pct(worst.is_finite().then_some(worst))
                )?;
            }
            writeln!(md)?;
        }
    }

    // On stderr: the report stamps every result with the same, so the document has it once.
    let steal = cpu::steal_percent(steal_before, cpu::steal_ticks());
    eprintln!(
        "run: {:.0} s; load average {} → {}; steal {}",
        t0.elapsed().as_secs_f64(),
        load_before.map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        cpu::load_average().map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        steal.map_or("unknown".into(), |s| format!("{s:.1} %"))
    );
    print!("{md}");
    Ok(())
}
