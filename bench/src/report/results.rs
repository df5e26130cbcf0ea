//! A step's result as a file: a header line with how it was measured, then exactly what the
//! benchmark printed. One file per step, so rerunning one area (`report --only AREA`) keeps
//! the stored results of the others, each with its own date and machine.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

/// How a result was measured; shown beside its table.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Provenance {
    /// The command as a user types it from the repository root.
    pub command: String,
    pub started_utc: String,
    pub wall_s: f64,
    /// Share of CPU time the hypervisor stole during the run, %, when /proc/stat has it.
    pub steal_pct: Option<f64>,
    /// 1-minute load average before and after.
    pub load: Option<[f64; 2]>,
    pub machine: String,
    /// A `--quick` result: the table's shape only, never published.
    pub quick: bool,
}

/// A stored step result.
#[derive(Clone, Debug, PartialEq)]
pub struct StepResult {
    pub provenance: Provenance,
    pub body: String,
}

const HEADER_START: &str = "<!-- report ";
const HEADER_END: &str = " -->";

/// `DIR/AREA-N-BIN.md`: the file of step `index` of an area.
pub fn path_of(dir: &Path, area: &str, index: usize, bin: &str) -> PathBuf {
    dir.join(format!("{area}-{}-{bin}.md", index + 1))
}

pub fn write(path: &Path, result: &StepResult) -> anyhow::Result<()> {
    let header = serde_json::to_string(&result.provenance).context("encoding a result header")?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let text = format!("{HEADER_START}{header}{HEADER_END}\n{}", result.body);
    std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
}

pub fn read(path: &Path) -> anyhow::Result<StepResult> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let (first, body) = text.split_once('\n').unwrap_or((&text, ""));
    let Some(json) = first
        .strip_prefix(HEADER_START)
        .and_then(|s| s.strip_suffix(HEADER_END))
    else {
        bail!(
            "{}: line 1 is not a result header (`{HEADER_START}{{…}}{HEADER_END}`)",
            path.display()
        );
    };
    let provenance = serde_json::from_str(json)
        .with_context(|| format!("{}: line 1: the result header", path.display()))?;
    Ok(StepResult {
        provenance,
        body: body.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_names_a_bad_header() {
        let dir = tempfile::tempdir().expect("tempdir");
        let r = StepResult {
            provenance: Provenance {
                command: "target/release/lasa".into(),
                started_utc: "2026-12-15 06:00 UTC".into(),
                wall_s: 1.5,
                steal_pct: Some(0.5),
                load: Some([1.0, 1.2]),
                machine: "m".into(),
                quick: false,
            },
            body: "| a |\n| --- |\n| 1 |\n".into(),
        };
        let p = path_of(dir.path(), "model", 0, "lasa");
        write(&p, &r).expect("write");
        assert_eq!(read(&p).expect("read"), r);
        std::fs::write(&p, "| a |\n").expect("write");
        let e = format!("{:#}", read(&p).unwrap_err());
        assert!(e.contains("model-1-lasa.md: line 1"), "{e}");
    }
}
