//! `shared-intent rollout`: integrate the model from a start to a goal, CSV `t,x,y[,z]`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use glam::DVec3;

use crate::behavior::{GoalChange, Model, RolloutOptions};

/// Arguments of `shared-intent rollout`.
#[derive(Debug, clap::Args)]
pub struct RolloutArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// Start point `x,y[,z]` (model units).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub start: PointArg,
    /// Goal `x,y[,z]`; default the origin (the model's own target).
    #[arg(long, value_parser = parse_point, allow_hyphen_values = true)]
    pub goal: Option<PointArg>,
    /// Switch to another goal at a step, `STEP:x,y[,z]` (repeatable; paper Fig. 3d).
    #[arg(long = "goal-change", value_parser = parse_change, allow_hyphen_values = true)]
    pub goal_changes: Vec<ChangeArg>,
    /// Euler step, seconds.
    #[arg(long, default_value_t = RolloutOptions::default().dt)]
    pub dt: f64,
    /// Step limit.
    #[arg(long, default_value_t = RolloutOptions::default().max_steps)]
    pub max_steps: usize,
    /// Stop once this close to the goal (model units).
    #[arg(long, default_value_t = RolloutOptions::default().tolerance)]
    pub tolerance: f64,
    /// Write the CSV here instead of stdout.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// A point given on the command line, `x,y` or `x,y,z`.
#[derive(Debug, Clone, PartialEq)]
pub struct PointArg(pub Vec<f64>);

/// Parses `x,y` or `x,y,z` into finite numbers.
pub fn parse_point(s: &str) -> Result<PointArg, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?} is not a point x,y or x,y,z"))?;
    if !(2..=3).contains(&v.len()) {
        return Err(format!(
            "{s:?} has {} coordinates; expected 2 or 3",
            v.len()
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        return Err(format!("{s:?} has a coordinate that is not finite"));
    }
    Ok(PointArg(v))
}

/// A change of goal given on the command line, `STEP:x,y[,z]`.
#[derive(Debug, Clone, PartialEq)]
pub struct ChangeArg {
    pub step: usize,
    pub goal: PointArg,
}

/// Parses `STEP:x,y[,z]`.
pub fn parse_change(s: &str) -> Result<ChangeArg, String> {
    let (step, point) = s
        .split_once(':')
        .ok_or_else(|| format!("{s:?} is not STEP:x,y[,z]"))?;
    let step = step
        .trim()
        .parse()
        .map_err(|_| format!("{s:?}: step {step:?} is not a non-negative integer"))?;
    Ok(ChangeArg {
        step,
        goal: parse_point(point)?,
    })
}

/// The point as a DVec3, checked against the model's dimension.
pub fn to_model_point(v: &[f64], dim: usize, what: &str) -> anyhow::Result<DVec3> {
    if v.len() != dim {
        anyhow::bail!(
            "{what} has {} coordinates but the model is {dim}-D",
            v.len()
        );
    }
    Ok(DVec3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0)))
}

pub fn run(args: RolloutArgs) -> anyhow::Result<()> {
    let model = Model::load(&args.model).context("loading the model")?;
    let d = model.dim();
    let start = to_model_point(&args.start.0, d, "--start")?;
    let goal = match &args.goal {
        Some(g) => to_model_point(&g.0, d, "--goal")?,
        None => DVec3::ZERO,
    };
    if !(args.dt.is_finite() && args.dt > 0.0) {
        anyhow::bail!("--dt must be a positive number of seconds, got {}", args.dt);
    }
    if !(args.tolerance.is_finite() && args.tolerance >= 0.0) {
        anyhow::bail!("--tolerance must be non-negative, got {}", args.tolerance);
    }
    let opts = RolloutOptions {
        dt: args.dt,
        tolerance: args.tolerance,
        max_steps: args.max_steps,
    };
    let mut changes = Vec::with_capacity(args.goal_changes.len());
    for c in &args.goal_changes {
        changes.push(GoalChange {
            step: c.step,
            goal: to_model_point(&c.goal.0, d, "--goal-change")?,
        });
    }
    changes.sort_by_key(|c| c.step);
    let r = model
        .gmr()
        .rollout_with_changes(start, goal, &changes, &opts);
    let mut out: Box<dyn Write> = match &args.out {
        Some(p) => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
        )),
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    let write = |out: &mut Box<dyn Write>| -> std::io::Result<()> {
        writeln!(out, "{}", if d == 3 { "t,x,y,z" } else { "t,x,y" })?;
        for (i, p) in r.points.iter().enumerate() {
            let t = i as f64 * opts.dt;
            if d == 3 {
                writeln!(out, "{t},{},{},{}", p.x, p.y, p.z)?;
            } else {
                writeln!(out, "{t},{},{}", p.x, p.y)?;
            }
        }
        out.flush()
    };
    write(&mut out).context("writing the rollout")?;
    if !r.converged {
        eprintln!(
            "warning: the rollout did not reach the goal within {} of it in {} steps",
            opts.tolerance, opts.max_steps
        );
    }
    Ok(())
}
