//! The benchmark report: runs every benchmark binary, keeps what each printed, and writes
//! BENCHMARKS.md from those results — so every figure in it was printed by the command shown
//! beside it, on the machine and at the time shown, and nothing in it is typed by hand.
//!
//! Layout: [`areas`] is the list of what is measured (one section per area, each a few
//! steps, each a benchmark command with its full and quick arguments); [`runner`] runs a
//! step and records how (date, wall time, the host's steal, load); [`results`] stores each
//! step's output as a file, so areas can be rerun one at a time (`--only`) without losing
//! the others; [`document`] assembles BENCHMARKS.md from the stored results; [`machine`]
//! describes the host.

pub mod areas;
pub mod document;
pub mod machine;
#[cfg(test)]
mod published;
pub mod results;
pub mod runner;

use std::path::Path;

use anyhow::{bail, Context};

use areas::{Area, AREAS};
use document::AreaResults;
use runner::RunPlan;

/// Every area's stored results under `root` (the repository root). A missing result, or one
/// measured with other arguments than the area now names, is an error: the document never
/// shows a table that the command beside it does not make.
pub fn stored(root: &Path, plan: &RunPlan) -> anyhow::Result<Vec<AreaResults<'static>>> {
    let dir = root.join(&plan.results_dir);
    AREAS
        .iter()
        .map(|area: &'static Area| {
            let steps = area
                .steps
                .iter()
                .enumerate()
                .map(|(i, step)| {
                    let path = results::path_of(&dir, area.id, i, step.bin);
                    let hint = format!(
                        "run `target/release/report{} --only {}`",
                        if plan.quick { " --quick" } else { "" },
                        area.id
                    );
                    let r = results::read(&path).with_context(|| hint.clone())?;
                    let now = runner::command_line(step, &runner::arguments(step, plan));
                    if r.provenance.command != now {
                        bail!(
                            "{}: measured with `{}`, but area {} now runs `{now}`; {hint}",
                            path.display(),
                            r.provenance.command,
                            area.id
                        );
                    }
                    Ok(r)
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            Ok(AreaResults { area, steps })
        })
        .collect()
}
