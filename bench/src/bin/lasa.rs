//! The LASA benchmark under the protocol of the published SEDS figures: for every
//! single-pattern shape, train on demos 0-3, test on demos 4-6, every 2nd sample, K by BIC,
//! MSE objective; prints a markdown table per shape, the means, and the SEDS reference.
//!
//! `cargo run --release -p shared-intent-bench --bin lasa [-- --k-max 15 --repeats 3]`

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use clap::Parser;
use shared_intent::behavior::{
    learn_tuned, load_demos, metrics, preprocess::preprocess, ComponentChoice, LearnOptions,
    Objective, SedsTuning,
};

#[derive(Debug, Parser)]
#[command(about = "LASA benchmark (SEDS protocol)")]
struct Args {
    /// Directory of LASA CSV files; default: the first `shared/datasets/lasa` found above the repository.
    #[arg(long)]
    data: Option<PathBuf>,
    /// Largest K tried by BIC (the published protocol's 15).
    #[arg(long, default_value_t = shared_intent::behavior::DEFAULT_MAX_COMPONENTS)]
    k_max: usize,
    /// Learning runs per shape (the time reported is the median; figures are from the first run).
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Only shapes whose name contains one of these (comma-separated).
    #[arg(long)]
    only: Option<String>,
    /// Keep every n-th sample.
    #[arg(long, default_value_t = 2)]
    subsample: usize,
    /// L-BFGS iteration limit.
    #[arg(long, default_value_t = LearnOptions::default().max_iterations)]
    max_iterations: usize,
    /// Seed of the k-means++ initialisation.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Trim samples slower than this fraction of the peak speed at both ends (0: none, as the protocol).
    #[arg(long, default_value_t = 0.0)]
    trim: f64,
    /// SEDS stability margin δ (normalised units).
    #[arg(long, default_value_t = SedsTuning::default().delta)]
    delta: f64,
    /// Variance floor of Σ_ξ (normalised units).
    #[arg(long, default_value_t = SedsTuning::default().sigma_floor)]
    sigma_floor: f64,
    /// Weight of the position-density regulariser of the MSE.
    #[arg(long, default_value_t = SedsTuning::default().density_weight)]
    density_weight: f64,
    /// Exponent of the slow-sample weights of the MSE (0 = plain MSE).
    #[arg(long, default_value_t = SedsTuning::default().speed_weight_gamma)]
    speed_weight_gamma: f64,
    /// SEDS optimisations per shape from different GMM initialisations (lowest cost wins).
    #[arg(long, default_value_t = SedsTuning::default().restarts)]
    restarts: usize,
    /// Weight of the direction term 1 − cos(f̂, ξ̇) added to the MSE (0 = none).
    #[arg(long, default_value_t = SedsTuning::default().direction_weight)]
    direction_weight: f64,
    /// Weight of the local-fit term Σ_k h_k ½|A^k ξ − ξ̇|² added to the MSE (0 = none).
    #[arg(long, default_value_t = SedsTuning::default().local_fit_weight)]
    local_fit_weight: f64,
    /// EM runs per K from different k-means++ draws, the best log-likelihood kept (1 = one run).
    #[arg(long, default_value_t = SedsTuning::default().em_inits)]
    em_inits: usize,
    /// Start EM from the time-based partition (each component one phase) instead of k-means++.
    #[arg(long)]
    time_based_init: bool,
    /// Moving-average window (samples) of the preprocessing; 1 = none (the protocol).
    #[arg(long, default_value_t = 1)]
    smoothing: usize,
    /// Demonstrations learned from (the protocol: 0-3). With `--test-demos 3` and
    /// `--train-demos 0-2` the "test" columns are a validation split of the training demos,
    /// for choosing options without looking at demos 4-6.
    #[arg(long, default_value = "0-3", value_parser = shared_intent::behavior::preprocess::parse_range)]
    train_demos: (usize, usize),
    /// Demonstrations scored as "test" (the protocol: 4-6).
    #[arg(long, default_value = "4-6", value_parser = shared_intent::behavior::preprocess::parse_range)]
    test_demos: (usize, usize),
    /// Objective: mse or likelihood.
    #[arg(long, default_value = "mse")]
    objective: String,
}

/// SEDS per-shape reference (train RMSE, test RMSE, train ė, test ė) from the dataset README.
/// (shape, train RMSE, test RMSE, train ė, test ė).
type SedsRow = (&'static str, f64, f64, f64, f64);

const SEDS: &[SedsRow] = &[
    ("Angle", 4.69, 9.24, 0.021, 0.027),
    ("BendedLine", 4.13, 8.25, 0.304, 0.276),
    ("DoubleBendedLine", 3.02, 2.96, 0.181, 0.149),
    ("heee", 4.34, 6.01, 0.050, 0.071),
    ("JShape", 2.78, 5.06, 0.024, 0.111),
    ("Leaf_1", 4.86, 5.81, 0.241, 0.216),
    ("Line", 3.53, 14.41, 0.039, 0.078),
    ("LShape", 3.29, 7.07, 0.036, 0.060),
    ("PShape", 2.75, 3.62, 0.029, 0.039),
    ("RShape", 2.77, 4.84, 0.036, 0.100),
    ("Saeghe", 3.33, 5.39, 0.059, 0.192),
    ("Sharpc", 4.44, 7.29, 0.035, 0.069),
    ("Spoon", 1.67, 2.52, 0.013, 0.025),
    ("Sshape", 6.35, 7.81, 0.063, 0.102),
    ("Trapezoid", 2.51, 4.43, 0.015, 0.043),
    ("Worm", 1.70, 2.19, 0.018, 0.035),
    ("Zshape", 4.70, 10.70, 0.027, 0.141),
];

fn find_data() -> Option<PathBuf> {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).parent()?;
    repo.ancestors()
        .skip(1)
        .map(|a| a.join("shared/datasets/lasa"))
        .find(|p| p.is_dir())
}

struct Row {
    shape: String,
    k: usize,
    train: metrics::ModelMetrics,
    test: metrics::ModelMetrics,
    /// The ė no model with A + Aᵀ ≺ 0 can beat on the test demos.
    test_edot_floor: f64,
    grid_converged: usize,
    grid_starts: usize,
    seconds: f64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let dir = match args.data.clone().or_else(find_data) {
        Some(d) => d,
        None => bail!(
            "no LASA data: pass --data DIR (looked for shared/datasets/lasa above the repository)"
        ),
    };
    let objective = match args.objective.as_str() {
        "mse" => Objective::Mse,
        "likelihood" => Objective::Likelihood,
        o => bail!("unknown objective {o:?} (mse or likelihood)"),
    };
    let mut shapes: Vec<PathBuf> = std::fs::read_dir(&dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .filter(|p| {
            let name = p.file_stem().and_then(|s| s.to_str()).unwrap_or("");
            !name.starts_with("Multi_Models")
                && args
                    .only
                    .as_deref()
                    .is_none_or(|o| o.split(',').any(|p| name.contains(p)))
        })
        .collect();
    shapes.sort_by_key(|p| p.file_stem().map(|s| s.to_ascii_lowercase()));
    if shapes.is_empty() {
        bail!("no single-pattern shapes in {}", dir.display());
    }
    let tuning = SedsTuning {
        delta: args.delta,
        sigma_floor: args.sigma_floor,
        density_weight: args.density_weight,
        speed_weight_gamma: args.speed_weight_gamma,
        restarts: args.restarts,
        direction_weight: args.direction_weight,
        local_fit_weight: args.local_fit_weight,
        em_inits: args.em_inits,
        time_based_init: args.time_based_init,
    };
    let mut rows = Vec::new();
    for path in &shapes {
        let shape = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("?")
            .to_string();
        let demos = load_demos(path)?;
        let mut opts = LearnOptions {
            components: ComponentChoice::Auto { max: args.k_max },
            objective,
            max_iterations: args.max_iterations,
            ..LearnOptions::default()
        };
        opts.preprocessing.train_demos = Some(args.train_demos);
        opts.preprocessing.smoothing_window = args.smoothing;
        opts.preprocessing.subsample = args.subsample;
        opts.seed = args.seed;
        opts.preprocessing.trim_speed_fraction = args.trim;
        let mut times = Vec::new();
        let mut model = None;
        for _ in 0..args.repeats.max(1) {
            let t = Instant::now();
            let m = learn_tuned(&demos, &opts, &tuning, &mut |_| {})
                .with_context(|| format!("learning {shape}"))?;
            times.push(t.elapsed().as_secs_f64());
            model.get_or_insert(m);
        }
        let Some(model) = model else { continue };
        times.sort_by(f64::total_cmp);
        let train_set = preprocess(&demos, &model.preprocessing)?;
        let mut test_p = model.preprocessing.clone();
        test_p.train_demos = Some(args.test_demos);
        let test_set = preprocess(&demos, &test_p)?;
        let eig = model.params.max_sym_eig();
        let (train, grid) = metrics::evaluate(model.gmr(), eig, &train_set);
        let (test, _) = metrics::evaluate(model.gmr(), eig, &test_set);
        eprintln!(
            "{shape}: K={} train {:.2} test {:.2} ė {:.3}/{:.3} conv {:.3} {:.2}s",
            model.training.components,
            train.vrmse,
            test.vrmse,
            train.edot,
            test.edot,
            grid.fraction,
            times[times.len() / 2]
        );
        rows.push(Row {
            shape,
            k: model.training.components,
            train,
            test,
            test_edot_floor: metrics::edot_lower_bound(&test_set),
            grid_converged: grid.converged,
            grid_starts: grid.starts,
            seconds: times[times.len() / 2],
        });
    }
    print_table(&rows, &args);
    Ok(())
}

fn print_table(rows: &[Row], args: &Args) {
    println!(
        "Protocol: train demos {}-{}, test {}-{}, every {} sample(s), smoothing {}, K by BIC up to {}, objective {}, L-BFGS ≤ {} iterations, seed {}, trim {}; tuning δ {}, Σ floor {}, density weight {}, speed-weight γ {}, direction weight {}, local-fit weight {}, restarts {}, EM inits {}, time-based init {}; time = median of {} learning run(s).\n",
        args.train_demos.0, args.train_demos.1, args.test_demos.0, args.test_demos.1,
        args.subsample, args.smoothing, args.k_max, args.objective, args.max_iterations, args.seed, args.trim,
        args.delta, args.sigma_floor, args.density_weight, args.speed_weight_gamma, args.direction_weight, args.local_fit_weight, args.restarts, args.em_inits, args.time_based_init, args.repeats.max(1)
    );
    println!("| shape | K | train vRMSE | test vRMSE | SEDS train / test vRMSE | train ė | test ė | SEDS train / test ė | test ė floor | train DTWD | test DTWD | max eig(A+Aᵀ) | converged | learn s |");
    println!(
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    );
    for r in rows {
        let seds = SEDS
            .iter()
            .find(|s| s.0 == r.shape)
            .map(|s| {
                (
                    format!("{:.2} / {:.2}", s.1, s.2),
                    format!("{:.3} / {:.3}", s.3, s.4),
                )
            })
            .unwrap_or_else(|| ("–".into(), "–".into()));
        println!(
            "| {} | {} | {:.2} | {:.2} | {} | {:.3} | {:.3} | {} | {:.3} | {:.0} | {:.0} | {:.3e} | {}/{} | {:.3} |",
            r.shape,
            r.k,
            r.train.vrmse,
            r.test.vrmse,
            seds.0,
            r.train.edot,
            r.test.edot,
            seds.1,
            r.test_edot_floor,
            r.train.dtwd,
            r.test.dtwd,
            r.train.max_sym_eig,
            r.grid_converged,
            r.grid_starts,
            r.seconds
        );
    }
    let n = rows.len().max(1) as f64;
    let mean = |f: &dyn Fn(&Row) -> f64| rows.iter().map(f).sum::<f64>() / n;
    let std = |f: &dyn Fn(&Row) -> f64| {
        let m = mean(f);
        (rows.iter().map(|r| (f(r) - m).powi(2)).sum::<f64>() / n).sqrt()
    };
    let mut secs: Vec<f64> = rows.iter().map(|r| r.seconds).collect();
    secs.sort_by(f64::total_cmp);
    let worst_eig = rows
        .iter()
        .map(|r| r.train.max_sym_eig)
        .fold(f64::NEG_INFINITY, f64::max);
    let worst_conv = rows
        .iter()
        .map(|r| r.train.converged_fraction)
        .fold(f64::INFINITY, f64::min);
    println!("\n| means over {} shapes (± std) | train vRMSE | test vRMSE | train ė | test ė | train DTWD | test DTWD |", rows.len());
    println!("| --- | --- | --- | --- | --- | --- | --- |");
    println!(
        "| this model | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.0} ± {:.0} | {:.0} ± {:.0} |",
        mean(&|r| r.train.vrmse), std(&|r| r.train.vrmse),
        mean(&|r| r.test.vrmse), std(&|r| r.test.vrmse),
        mean(&|r| r.train.edot), std(&|r| r.train.edot),
        mean(&|r| r.test.edot), std(&|r| r.test.edot),
        mean(&|r| r.train.dtwd), std(&|r| r.train.dtwd),
        mean(&|r| r.test.dtwd), std(&|r| r.test.dtwd),
    );
    let seds: Vec<_> = SEDS
        .iter()
        .filter(|s| rows.iter().any(|r| r.shape == s.0))
        .collect();
    if !seds.is_empty() {
        let m = |f: &dyn Fn(&SedsRow) -> f64| {
            seds.iter().map(|s| f(s)).sum::<f64>() / seds.len() as f64
        };
        println!(
            "| SEDS, per-shape table, same {} shapes | {:.2} | {:.2} | {:.3} | {:.3} | – | – |",
            seds.len(),
            m(&|s| s.1),
            m(&|s| s.2),
            m(&|s| s.3),
            m(&|s| s.4)
        );
    }
    println!("| SEDS (README, 26 shapes) | 3.58 ± 1.21 | 6.34 ± 6.70 | 0.066 ± 0.070 | 0.099 ± 0.062 | 2782 ± 4182 | 3954 ± 7406 |");
    println!(
        "\nMean test ė floor (the least any model with A^k + A^kᵀ ≺ 0 can reach on the test demos): {:.3}.",
        mean(&|r| r.test_edot_floor)
    );
    println!(
        "\nWorst max eig(A^k + A^kᵀ) over all shapes: {worst_eig:.3e}; worst converged fraction: {worst_conv:.4}; learning time per shape: median {:.3} s, max {:.3} s.",
        secs.get(secs.len() / 2).copied().unwrap_or(f64::NAN),
        secs.last().copied().unwrap_or(f64::NAN)
    );
}
