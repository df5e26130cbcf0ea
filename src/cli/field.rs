//! `shared-intent field`: the model's velocity at given points, CSV `x,y[,z],vx,vy[,vz]`.

use std::io::Write;
use std::path::PathBuf;

use anyhow::Context;
use glam::DVec3;

use crate::behavior::Model;

/// Arguments of `shared-intent field`.
#[derive(Debug, clap::Args)]
pub struct FieldArgs {
    /// The model file.
    #[arg(long)]
    pub model: PathBuf,
    /// CSV of points `x,y[,z]`, one per line, with or without a header line.
    #[arg(long)]
    pub points: PathBuf,
}

pub fn run(args: FieldArgs) -> anyhow::Result<()> {
    let model = Model::load(&args.model).context("loading the model")?;
    let d = model.dim();
    let text = std::fs::read_to_string(&args.points)
        .with_context(|| format!("reading {}", args.points.display()))?;
    let name = args.points.display();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(
        out,
        "{}",
        if d == 3 {
            "x,y,z,vx,vy,vz"
        } else {
            "x,y,vx,vy"
        }
    )?;
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let parsed: Result<Vec<f64>, _> = cells.iter().map(|c| c.parse::<f64>()).collect();
        let v = match parsed {
            Ok(v) => v,
            // A first line of names is a header.
            Err(_) if i == 0 && cells.iter().all(|c| c.parse::<f64>().is_err()) => continue,
            Err(_) => anyhow::bail!("{name}: line {}: {line:?} is not a list of numbers", i + 1),
        };
        if v.len() != d {
            anyhow::bail!(
                "{name}: line {}: {} coordinates but the model is {d}-D",
                i + 1,
                v.len()
            );
        }
        if v.iter().any(|x| !x.is_finite()) {
            anyhow::bail!("{name}: line {}: a coordinate is NaN or infinite", i + 1);
        }
        let p = DVec3::new(v[0], v[1], v.get(2).copied().unwrap_or(0.0));
        let f = model.gmr().velocity(p);
        if d == 3 {
            writeln!(out, "{},{},{},{},{},{}", p.x, p.y, p.z, f.x, f.y, f.z)?;
        } else {
            writeln!(out, "{},{},{},{}", p.x, p.y, f.x, f.y)?;
        }
    }
    out.flush()?;
    Ok(())
}
