//! Demonstrations: CSV files with a header `demo,t,x,y[,z]`, optional `vx,vy[,vz]`; any other
//! column (LASA's `ax,ay`, for instance) is ignored, so the LASA files load as they are.
//!
//! Every problem in a file is reported with the file and, where it has one, the line, because
//! a demonstration recorded by hand is exactly the input that goes wrong.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::DVec3;

use super::BehaviorError;
use crate::table::{CsvError, CsvOptions, CsvTable};

/// One demonstration: samples in time order. 2-D demonstrations have z = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    /// The value of the `demo` column.
    pub index: usize,
    pub times: Vec<f64>,
    pub positions: Vec<DVec3>,
    pub velocities: Vec<DVec3>,
}

impl Demonstration {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Mean sample period, seconds (used as the Euler step when reproducing it).
    pub fn mean_period(&self) -> f64 {
        match (self.times.first(), self.times.last()) {
            (Some(a), Some(b)) if self.times.len() > 1 => (b - a) / (self.times.len() - 1) as f64,
            _ => 0.0,
        }
    }
}

/// A set of demonstrations of one dimension, sorted by index, with the warnings loading
/// produced (problems that do not stop learning but that a user should see).
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    /// 2 or 3.
    pub dim: usize,
    pub demos: Vec<Demonstration>,
    pub warnings: Vec<String>,
}

impl DemoSet {
    /// Total number of samples over all demonstrations.
    pub fn samples(&self) -> usize {
        self.demos.iter().map(Demonstration::len).sum()
    }
}

/// Loads a demonstration file.
pub fn load_demos(path: &Path) -> Result<DemoSet, BehaviorError> {
    let file = std::fs::File::open(path).map_err(|source| BehaviorError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_demos(std::io::BufReader::new(file), path)
}

/// The columns this format knows, located in a header.
struct Columns {
    demo: usize,
    t: usize,
    pos: [Option<usize>; 3],
    vel: [Option<usize>; 3],
    dim: usize,
    has_velocity: bool,
}

const EXPECTED: &str =
    "expected a header naming the columns demo,t,x,y[,z] and optionally vx,vy[,vz]";

fn locate_columns(header: &[String], path: &Path) -> Result<Columns, BehaviorError> {
    let err = |reason: String| BehaviorError::DemoHeader {
        path: path.to_path_buf(),
        reason,
    };
    let names: Vec<String> = header.iter().map(|h| h.trim().to_lowercase()).collect();
    if names.iter().all(|n| n.is_empty()) {
        return Err(err(format!(
            "missing header: the first line is empty; {EXPECTED}"
        )));
    }
    if names.iter().any(|n| n.parse::<f64>().is_ok()) {
        return Err(err(format!(
            "missing header: the first line holds numbers ({}); {EXPECTED}",
            header.join(",")
        )));
    }
    let find = |name: &str| names.iter().position(|n| n == name);
    let required = |name: &str| {
        find(name).ok_or_else(|| {
            err(format!(
                "unknown header: no column `{name}` among [{}]; {EXPECTED}",
                names.join(",")
            ))
        })
    };
    let demo = required("demo")?;
    let t = required("t")?;
    let x = required("x")?;
    let y = required("y")?;
    let z = find("z");
    let (vx, vy, vz) = (find("vx"), find("vy"), find("vz"));
    let dim = if z.is_some() { 3 } else { 2 };
    let mixed = |reason: String| BehaviorError::DemoMixedDimensions {
        path: path.to_path_buf(),
        line: 1,
        reason,
    };
    let has_velocity = vx.is_some() || vy.is_some() || vz.is_some();
    if has_velocity {
        if vx.is_none() || vy.is_none() {
            return Err(err(format!(
                "velocity columns are incomplete: need both vx and vy, found [{}]",
                names.join(",")
            )));
        }
        if dim == 3 && vz.is_none() {
            return Err(mixed(
                "positions are 3-D (column z) but velocities are 2-D (no column vz)".into(),
            ));
        }
        if dim == 2 && vz.is_some() {
            return Err(mixed(
                "velocities are 3-D (column vz) but positions are 2-D (no column z)".into(),
            ));
        }
    }
    Ok(Columns {
        demo,
        t,
        pos: [Some(x), Some(y), z],
        vel: [vx, vy, vz],
        dim,
        has_velocity,
    })
}

struct Builder {
    times: Vec<f64>,
    positions: Vec<DVec3>,
    velocities: Vec<DVec3>,
    /// The file line of each sample, to name it when a derived value is unusable.
    lines: Vec<u64>,
}

/// Parses demonstrations from CSV text; `origin` names the source in errors.
pub fn parse_demos<R: std::io::Read>(reader: R, origin: &Path) -> Result<DemoSet, BehaviorError> {
    let path = || origin.to_path_buf();
    let options = CsvOptions {
        flexible: true,
        comment: None,
    };
    let mut table = CsvTable::from_reader(reader, origin, options).map_err(from_csv)?;
    if table.header().is_empty() {
        return Err(BehaviorError::DemoHeader {
            path: path(),
            reason: format!("missing header: the file is empty; {EXPECTED}"),
        });
    }
    let cols = locate_columns(table.header(), origin)?;
    let mut demos: BTreeMap<usize, Builder> = BTreeMap::new();
    while let Some(row) = table.next_row().map_err(from_csv)? {
        let line = row.line();
        if row.is_blank() {
            continue;
        }
        let value_err = |reason: String| BehaviorError::DemoValue {
            path: path(),
            line,
            reason,
        };
        let number = |i: usize, name: &str| row.number(i, name).map_err(from_csv);
        let need = |i: usize, name: &str| row.required_number(i, name).map_err(from_csv);
        let demo_text = row.text(cols.demo, "demo").map_err(from_csv)?;
        let index: usize = demo_text
            .parse::<usize>()
            .ok()
            .or_else(|| {
                demo_text
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.fract() == 0.0 && *v >= 0.0 && *v < 1e9)
                    .map(|v| v as usize)
            })
            .ok_or_else(|| {
                value_err(format!(
                    "column `demo`: {demo_text:?} is not a non-negative integer"
                ))
            })?;
        let t = need(cols.t, "t")?;
        let mut p = DVec3::ZERO;
        let mut v = DVec3::ZERO;
        const POS: [&str; 3] = ["x", "y", "z"];
        const VEL: [&str; 3] = ["vx", "vy", "vz"];
        for a in 0..cols.dim {
            if let Some(i) = cols.pos[a] {
                match number(i, POS[a])? {
                    Some(x) => p[a] = x,
                    None if a == 2 => {
                        return Err(BehaviorError::DemoMixedDimensions {
                            path: path(),
                            line,
                            reason: "the header declares 3-D positions (column z) but this row has no z value".into(),
                        })
                    }
                    None => return Err(value_err(format!("column `{}` is empty", POS[a]))),
                }
            }
            if cols.has_velocity {
                if let Some(i) = cols.vel[a] {
                    match number(i, VEL[a])? {
                        Some(x) => v[a] = x,
                        None if a == 2 => {
                            return Err(BehaviorError::DemoMixedDimensions {
                                path: path(),
                                line,
                                reason: "the header declares 3-D velocities (column vz) but this row has no vz value".into(),
                            })
                        }
                        None => return Err(value_err(format!("column `{}` is empty", VEL[a]))),
                    }
                }
            }
        }
        let b = demos.entry(index).or_insert_with(|| Builder {
            times: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
            lines: Vec::new(),
        });
        if let Some(&last) = b.times.last() {
            if t <= last {
                return Err(value_err(format!(
                    "time {t} of demonstration {index} does not increase (previous sample at {last})"
                )));
            }
        }
        b.times.push(t);
        b.positions.push(p);
        b.velocities.push(v);
        b.lines.push(line);
    }
    if demos.is_empty() {
        return Err(BehaviorError::NoDemos { path: path() });
    }
    let mut out = Vec::with_capacity(demos.len());
    for (index, mut b) in demos {
        if b.times.len() < 3 {
            return Err(BehaviorError::DemoTooShort {
                path: path(),
                demo: index,
                samples: b.times.len(),
            });
        }
        if !cols.has_velocity {
            b.velocities = forward_differences(&b.times, &b.positions);
            // Finite positions a tiny time step apart can still give an infinite speed.
            if let Some(i) = b.velocities.iter().position(|v| !v.is_finite()) {
                return Err(BehaviorError::DemoValue {
                    path: path(),
                    line: b.lines[i + 1],
                    reason: format!(
                        "demonstration {index}: the velocity from the previous sample (t = {:?}) to this one (t = {:?}) is not finite (|Δx| / Δt overflows)",
                        b.times[i], b.times[i + 1]
                    ),
                });
            }
        }
        out.push(Demonstration {
            index,
            times: b.times,
            positions: b.positions,
            velocities: b.velocities,
        });
    }
    let mut set = DemoSet {
        dim: cols.dim,
        demos: out,
        warnings: Vec::new(),
    };
    if let Some(w) = target_spread_warning(&set) {
        set.warnings.push(w);
    }
    Ok(set)
}

/// Velocities by forward difference with zero velocity at the last sample, as SEDS
/// computes them (the last sample is the target, where the motion stops).
pub fn forward_differences(times: &[f64], positions: &[DVec3]) -> Vec<DVec3> {
    let n = positions.len();
    let mut v = Vec::with_capacity(n);
    for i in 0..n.saturating_sub(1) {
        let dt = times[i + 1] - times[i];
        v.push((positions[i + 1] - positions[i]) / dt);
    }
    if n > 0 {
        v.push(DVec3::ZERO);
    }
    v
}

/// Demonstrations whose end points are more than 1% of the data's extent apart do not share
/// a target; learning shifts each to the origin, which the user should know about.
pub fn target_spread_warning(set: &DemoSet) -> Option<String> {
    let ends: Vec<DVec3> = set
        .demos
        .iter()
        .filter_map(|d| d.positions.last().copied())
        .collect();
    if ends.len() < 2 {
        return None;
    }
    let mean = ends.iter().copied().sum::<DVec3>() / ends.len() as f64;
    let spread = ends.iter().map(|e| e.distance(mean)).fold(0.0f64, f64::max);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for p in set.demos.iter().flat_map(|d| d.positions.iter()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let extent = (hi - lo).length();
    if spread > 0.01 * extent && spread > 0.0 {
        Some(format!(
            "demonstrations do not end at a common target: end points lie up to {spread:.4} from their mean ({:.1}% of the data's extent {extent:.4}); each is shifted so that its own end is the target",
            100.0 * spread / extent
        ))
    } else {
        None
    }
}

/// Writes demonstrations as CSV `demo,t,x,y[,z],vx,vy[,vz]`, readable by [`parse_demos`].
pub fn write_demos<W: std::io::Write>(set: &DemoSet, writer: W) -> Result<(), BehaviorError> {
    let io = |e: std::io::Error| BehaviorError::Io {
        path: PathBuf::from("<output>"),
        source: e,
    };
    let mut w = csv::Writer::from_writer(writer);
    let header: &[&str] = if set.dim == 3 {
        &["demo", "t", "x", "y", "z", "vx", "vy", "vz"]
    } else {
        &["demo", "t", "x", "y", "vx", "vy"]
    };
    w.write_record(header).map_err(|e| io(e.into()))?;
    let d = set.dim;
    let mut row: Vec<String> = Vec::with_capacity(8);
    for demo in &set.demos {
        for i in 0..demo.len() {
            row.clear();
            row.push(demo.index.to_string());
            row.push(demo.times[i].to_string());
            for a in 0..d {
                row.push(demo.positions[i][a].to_string());
            }
            for a in 0..d {
                row.push(demo.velocities[i][a].to_string());
            }
            w.write_record(&row).map_err(|e| io(e.into()))?;
        }
    }
    w.flush().map_err(io)
}

/// A CSV problem as a demonstration-file error: the same file and line, the same words.
fn from_csv(e: CsvError) -> BehaviorError {
    match e {
        CsvError::Io { path, source } => BehaviorError::Io { path, source },
        CsvError::Line {
            path,
            line,
            problem,
        } => BehaviorError::DemoValue {
            path,
            line,
            reason: problem.to_string(),
        },
    }
}
