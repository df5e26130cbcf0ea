//! `shared-intent learn`: demonstrations in, a stable model file out.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};

use crate::behavior::preprocess::parse_range;
use crate::behavior::{
    learn_lpv, learn_tuned, load_demos, ComponentChoice, LearnOptions, LearnProgress, LearnStage,
    LpvTuning, Objective, Preprocessing, SedsTuning, MAX_COMPONENTS,
};

/// Arguments of `shared-intent learn`.
#[derive(Debug, clap::Args)]
pub struct LearnArgs {
    /// Demonstrations, CSV with header `demo,t,x,y[,z]` and optionally `vx,vy[,vz]`; or an
    /// MCAP recording (`.mcap`, needs the `ros2` feature) whose `PoseStamped` hand poses are
    /// cut into approaches as `record` cuts a live stream.
    #[arg(long)]
    pub demos: PathBuf,
    /// Where to write the model (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// Use only the demonstrations with these indices, inclusive (`0-3`, or `2`).
    #[arg(long, value_parser = parse_range)]
    pub train_demos: Option<(usize, usize)>,
    /// Keep every N-th sample.
    #[arg(long, default_value_t = 1)]
    pub subsample: usize,
    /// Number of mixture components: `auto` (BIC over 1..=k-max) or a number.
    #[arg(long, default_value = "auto", value_parser = parse_components)]
    pub components: Components,
    /// Largest K that `--components auto` tries (the published LASA protocol's).
    #[arg(long, default_value_t = crate::behavior::DEFAULT_MAX_COMPONENTS)]
    pub k_max: usize,
    /// SEDS objective.
    #[arg(long, value_enum, default_value_t = ObjectiveArg::Mse)]
    pub objective: ObjectiveArg,
    /// Moving-average window (samples) applied to positions and velocities; 1 = none.
    #[arg(long, default_value_t = 1)]
    pub smoothing: usize,
    /// Trim samples slower than this fraction of the peak speed at both ends of each demo.
    #[arg(long, default_value_t = 0.0)]
    pub trim: f64,
    /// Do not shift each demonstration so that it ends at the origin.
    #[arg(long)]
    pub no_shift: bool,
    /// Length unit of the demonstrations (recorded in the model).
    #[arg(long, default_value = "mm")]
    pub unit: String,
    /// Seed of the k-means++ initialisation.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// L-BFGS iteration limit.
    #[arg(long, default_value_t = LearnOptions::default().max_iterations)]
    pub max_iterations: usize,
    /// Weight λ of the direction term λ·mean(1 − cos(f̂(ξ_i), ξ̇_i)) added to the MSE
    /// objective: it makes the fit care about the direction of the slow starts and ends of
    /// the demonstrations as much as about the fast middle (0 = plain SEDS MSE; ignored by
    /// the likelihood objective). The default was chosen on a validation split of the
    /// LASA training demos (BENCHMARKS.md, how the local-fit weight was chosen).
    #[arg(long, default_value_t = SedsTuning::default().direction_weight, value_parser = parse_weight)]
    pub direction_weight: f64,
    /// Weight μ of the local-fit term μ·mean(Σ_k h_k ½|A^k ξ_i − ξ̇_i|²) added to the MSE
    /// objective: every component must fit the samples it is responsible for, which stops
    /// overlapping components from cancelling large opposite rotations on the
    /// demonstrations and sending held-out starts the wrong way (0 = plain SEDS MSE;
    /// ignored by the likelihood objective). Default chosen as for --direction-weight.
    #[arg(long, default_value_t = SedsTuning::default().local_fit_weight, value_parser = parse_weight)]
    pub local_fit_weight: f64,
    /// EM runs per K from different k-means++ draws, the best log-likelihood kept
    /// (scikit-learn's n_init): the GMM that chooses K and starts SEDS then depends less on
    /// the seed, at the price of that many times the EM time. On LASA it did not lower the
    /// validation ė (BENCHMARKS.md, seeds and K ≤ 10), hence the default of one run.
    #[arg(long, default_value_t = u8::try_from(SedsTuning::default().em_inits).unwrap_or(1), value_parser = clap::value_parser!(u8).range(1..=100))]
    pub em_inits: u8,
    /// Start EM from SEDS's time-based partition (each component one phase of the motion)
    /// instead of k-means++: the model then no longer depends on --seed. On LASA it tied
    /// with k-means++ on validation (BENCHMARKS.md, seeds and K ≤ 10), so it is off.
    #[arg(long)]
    pub time_based_init: bool,
    /// The learner: `seds` (A^k + A^kᵀ ≺ 0) or `lpv` (LPV-DS: a GMM on positions and
    /// A^kᵀP + PA^k ≺ 0 for a learned P). The SEDS options above do not apply to `lpv`,
    /// whose settings are the ones cross-validated across LASA shapes (BENCHMARKS.md,
    /// the two learners).
    #[arg(long, value_enum, default_value_t = LearnerArg::Seds)]
    pub learner: LearnerArg,
    /// Also draw the learned field with the demonstrations and rollouts to this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
}

/// `--components`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Components {
    Auto,
    Fixed(usize),
}

fn parse_components(s: &str) -> Result<Components, String> {
    if s.eq_ignore_ascii_case("auto") {
        return Ok(Components::Auto);
    }
    match s.parse::<usize>() {
        Ok(k) if (1..=MAX_COMPONENTS).contains(&k) => Ok(Components::Fixed(k)),
        _ => Err(format!(
            "{s:?} is neither `auto` nor a number of components in 1..={MAX_COMPONENTS}"
        )),
    }
}

fn parse_weight(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(w) if w.is_finite() && w >= 0.0 => Ok(w),
        _ => Err(format!("{s:?} is not a finite non-negative number")),
    }
}

/// `--learner`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LearnerArg {
    /// SEDS (Khansari-Zadeh & Billard 2011).
    Seds,
    /// LPV-DS (Figueroa & Billard 2018).
    Lpv,
}

/// `--objective`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ObjectiveArg {
    /// Mean squared velocity error (SEDS default).
    Mse,
    /// Negative log-likelihood of the joint mixture.
    Likelihood,
}

pub fn run(args: LearnArgs) -> anyhow::Result<()> {
    let demos = if args.demos.extension().is_some_and(|e| e == "mcap") {
        demos_from_mcap(&args.demos)?
    } else {
        load_demos(&args.demos).context("loading demonstrations")?
    };
    for w in &demos.warnings {
        eprintln!("warning: {}: {w}", args.demos.display());
    }
    let opts = LearnOptions {
        preprocessing: Preprocessing {
            smoothing_window: args.smoothing,
            trim_speed_fraction: args.trim,
            shift_to_origin: !args.no_shift,
            subsample: args.subsample,
            train_demos: args.train_demos,
            length_unit: args.unit.clone(),
        },
        components: match args.components {
            Components::Auto => ComponentChoice::Auto { max: args.k_max },
            Components::Fixed(k) => ComponentChoice::Fixed(k),
        },
        objective: match args.objective {
            ObjectiveArg::Mse => Objective::Mse,
            ObjectiveArg::Likelihood => Objective::Likelihood,
        },
        seed: args.seed,
        max_iterations: args.max_iterations,
    };
    let learner = match args.learner {
        LearnerArg::Seds => "SEDS",
        LearnerArg::Lpv => "LPV-DS",
    };
    let bar = ProgressBar::new(opts.max_iterations as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} [{bar:30}] {pos}/{len} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let mut on_progress = |p: &LearnProgress| match p.stage {
        LearnStage::Bic { k, max } => {
            bar.set_message(format!("EM/BIC K={k}/{max}"));
            bar.tick();
        }
        LearnStage::Optimise { k } => {
            bar.set_message(format!("{learner} K={k} cost {:.5}", p.cost));
            bar.set_position(p.iteration as u64);
        }
        LearnStage::Done { .. } => bar.finish_and_clear(),
    };
    let tuning = SedsTuning {
        direction_weight: args.direction_weight,
        local_fit_weight: args.local_fit_weight,
        em_inits: usize::from(args.em_inits),
        time_based_init: args.time_based_init,
        ..SedsTuning::default()
    };
    let model = match args.learner {
        LearnerArg::Seds => learn_tuned(&demos, &opts, &tuning, &mut on_progress),
        LearnerArg::Lpv => learn_lpv(&demos, &opts, &LpvTuning::default(), &mut on_progress),
    }
    .with_context(|| format!("learning from {}", args.demos.display()))?;
    bar.finish_and_clear();
    model
        .save(&args.out)
        .with_context(|| format!("writing the model to {}", args.out.display()))?;
    let t = &model.training;
    eprintln!(
        "learned K={} ({}, {}) from {} samples of {} demos in {:.2} s: train vRMSE {:.3} {}/s, max eig(AᵀP+PA) {:.3e}, {} after {} iterations; wrote {}",
        t.components,
        model.learner.name(),
        t.objective,
        t.samples,
        t.demos,
        t.seconds,
        t.train_vrmse,
        model.preprocessing.length_unit,
        t.max_sym_eig,
        t.stop,
        t.iterations,
        args.out.display()
    );
    if let Some(png) = &args.plot {
        let opts = crate::plot::model::ModelPlotOptions {
            title: format!(
                "{} — learned from {}",
                args.out.display(),
                args.demos.display()
            ),
            ..Default::default()
        };
        crate::plot::model::plot_model(&model, Some(&demos), &opts, png)
            .with_context(|| format!("drawing {}", png.display()))?;
        eprintln!("wrote {}", png.display());
    }
    Ok(())
}

/// An MCAP recording's hand poses as demonstrations (approaches ending within 5 cm of a
/// recorded goal, as `record --goal-radius` defaults to).
#[cfg(feature = "ros2")]
fn demos_from_mcap(path: &std::path::Path) -> anyhow::Result<crate::behavior::DemoSet> {
    Ok(crate::ros2::mcap::load_demos(path, 0.05)?)
}

#[cfg(not(feature = "ros2"))]
fn demos_from_mcap(path: &std::path::Path) -> anyhow::Result<crate::behavior::DemoSet> {
    anyhow::bail!(
        "{}: reading MCAP needs the ros2 feature (cargo build --release --features ros2)",
        path.display()
    )
}
