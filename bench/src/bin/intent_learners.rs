//! Every predictor on models from both learners: the LASA intent benchmark (3 goals, 50 Hz,
//! test demos 4-6 of each shape, models from demos 0-3) for SEDS and LPV-DS models side by
//! side (the paper's scenarios, whose models SEDS learns, are `intent_study`'s).
//!
//! Held out: no predictor has a setting chosen on these figures (the paper's N = 12,
//! ε = 0.01, SPD horizon 10; the fusion adds none), and the LPV-DS learner runs with its
//! defaults, which leave-shapes-out cross-validation chose on the other shapes
//! (`lasa_learners`); every shape's figure is therefore a held-out figure.
//!
//! `cargo run --release -p shared-intent-bench --bin intent_learners`

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent::behavior::Learner;
use shared_intent::eval::evaluate::EvalOptions;
use shared_intent::eval::lasa::{self, LasaOptions, LasaReport};
use shared_intent::intent::Method;
use shared_intent_bench::cpu;

#[derive(Debug, Parser)]
#[command(about = "Every predictor on SEDS and LPV-DS models: the LASA intent benchmark")]
struct Args {
    /// Directory of LASA CSV files; default: the first `shared/datasets/lasa` above the repository.
    #[arg(long)]
    lasa: Option<PathBuf>,
    /// Only shapes whose name contains one of these (comma-separated; the quick run uses a few).
    #[arg(long)]
    only: Option<String>,
    /// Largest K for BIC in the LASA models (as the existing intent benchmark).
    #[arg(long, default_value_t = 10)]
    k_max: usize,
}

const METHODS: [Method; 5] = Method::ALL;
const PREDICTORS: [Method; 3] = [Method::Spd, Method::Sdd, Method::Fusion];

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

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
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
            ..Default::default()
        };
        let rep = lasa::run(&dir, &opts)
            .with_context(|| format!("LASA intent benchmark with {} models", learner.name()))?;
        eprintln!("LASA with {} models done", learner.name());
        reports.push((learner, rep));
    }
    writeln!(md, "LASA intent benchmark: {} single-pattern shapes, models from demos 0-3 (every 2nd sample, K by BIC ≤ {}), 3 test cases per shape (demos 4-6 at 50 Hz) among 3 goals; accuracy = share of samples from the N-th on whose most probable goal is the true one.\n", reports[0].1.shapes.len(), args.k_max)?;
    write!(md, "| shape |")?;
    for (learner, _) in &reports {
        for m in METHODS {
            write!(md, " {} {m} |", learner.name())?;
        }
    }
    writeln!(md)?;
    writeln!(
        md,
        "|{}",
        " --- |".repeat(1 + METHODS.len() * reports.len())
    )?;
    let shapes: Vec<String> = reports[0].1.shapes.iter().map(|s| s.0.clone()).collect();
    for shape in &shapes {
        write!(md, "| {shape} |")?;
        for (_, rep) in &reports {
            for m in METHODS {
                write!(md, " {} |", pct(shape_mean(rep, shape, m)))?;
            }
        }
        writeln!(md)?;
    }
    write!(md, "| **mean** |")?;
    for (_, rep) in &reports {
        for m in METHODS {
            write!(md, " **{}** |", pct(rep.mean(m)))?;
        }
    }
    writeln!(md, "\n")?;
    writeln!(
        md,
        "| models | predictor | mean over shapes | worst shape |"
    )?;
    writeln!(md, "| --- | --- | --- | --- |")?;
    for (learner, rep) in &reports {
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

    let steal = cpu::steal_percent(steal_before, cpu::steal_ticks());
    writeln!(
        md,
        "\nRun: {:.0} s; load average {} → {}; steal {}.",
        t0.elapsed().as_secs_f64(),
        load_before.map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        cpu::load_average().map_or("unknown".into(), |l| format!("{:.2}", l[0])),
        steal.map_or("unknown".into(), |s| format!("{s:.1} %"))
    )?;
    print!("{md}");
    Ok(())
}
