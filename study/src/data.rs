//! The evaluation's file formats: GOALS.csv (`id,x,y[,z]`) and TRAJ.csv
//! (`traj,t,x,y[,z],goal`, `goal` being the id of the goal intended at that sample; a change
//! of id inside a trajectory is a change of goal). Loaders check everything a script could
//! get wrong and say where.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use super::EvalError;
use crate::intent::MAX_GOALS;
use shared_intent_core::table::{CsvError, CsvOptions, CsvTable};

/// A candidate goal.
#[derive(Debug, Clone, PartialEq)]
pub struct Goal {
    pub id: String,
    pub position: DVec3,
}

/// The goals of a scene, in file order (the order of posteriors and priors).
#[derive(Debug, Clone, PartialEq)]
pub struct GoalSet {
    /// 2 or 3; 2-D positions have z = 0.
    pub dim: usize,
    pub goals: Vec<Goal>,
}

impl GoalSet {
    pub fn positions(&self) -> Vec<DVec3> {
        self.goals.iter().map(|g| g.position).collect()
    }

    pub fn index_of(&self, id: &str) -> Option<usize> {
        self.goals.iter().position(|g| g.id == id)
    }
}

/// One recorded or simulated approach, with the intended goal per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pub id: String,
    /// Seconds, strictly increasing.
    pub times: Vec<f64>,
    pub positions: Vec<DVec3>,
    /// Index into the goal set of the goal intended at each sample.
    pub goals: Vec<usize>,
}

impl Trajectory {
    pub fn len(&self) -> usize {
        self.times.len()
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// Causal velocity estimate at sample i: backward difference (forward at the first sample).
    pub fn velocity(&self, i: usize) -> DVec3 {
        let n = self.len();
        if n < 2 {
            return DVec3::ZERO;
        }
        let (a, b) = if i == 0 { (0, 1) } else { (i - 1, i) };
        let dt = self.times[b] - self.times[a];
        if dt > 0.0 {
            (self.positions[b] - self.positions[a]) / dt
        } else {
            DVec3::ZERO
        }
    }

    /// Sample indices where the intended goal changes (the first sample of the new goal).
    pub fn changes(&self) -> Vec<usize> {
        (1..self.len())
            .filter(|&i| self.goals[i] != self.goals[i - 1])
            .collect()
    }
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> EvalError + '_ {
    move |source| EvalError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn parse_err(path: &Path, line: u64, reason: String) -> EvalError {
    EvalError::Parse {
        path: path.to_path_buf(),
        line,
        reason,
    }
}

/// The evaluation files are strict (every row as long as the header) and may hold `#`
/// comment lines; reading goes through the core crate's one CSV reader.
fn table(path: &Path) -> Result<CsvTable<std::fs::File>, EvalError> {
    let options = CsvOptions {
        flexible: false,
        comment: Some(b'#'),
    };
    CsvTable::open(path, options).map_err(from_csv)
}

fn headers(table: &CsvTable<std::fs::File>) -> Vec<String> {
    table
        .header()
        .iter()
        .map(|s| s.to_ascii_lowercase())
        .collect()
}

/// A CSV problem as an evaluation-file error, with the same file and line.
fn from_csv(e: CsvError) -> EvalError {
    match e {
        CsvError::Io { path, source } => EvalError::Io { path, source },
        CsvError::Line {
            path,
            line,
            problem,
        } => EvalError::Parse {
            path,
            line,
            reason: problem.to_string(),
        },
    }
}

/// Loads GOALS.csv: `id,x,y` or `id,x,y,z`; at least 2 and at most [`MAX_GOALS`] goals,
/// unique ids, finite coordinates.
pub fn load_goals(path: &Path) -> Result<GoalSet, EvalError> {
    let mut rdr = table(path)?;
    let h = headers(&rdr);
    let dim = match h.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["id", "x", "y"] => 2,
        ["id", "x", "y", "z"] => 3,
        _ => {
            return Err(EvalError::Header {
                path: path.to_path_buf(),
                expected: "id,x,y or id,x,y,z",
                found: h.join(","),
            })
        }
    };
    let mut goals: Vec<Goal> = Vec::new();
    while let Some(rec) = rdr.next_row().map_err(from_csv)? {
        let line = rec.line();
        let id = rec
            .cell(0, "id")
            .map_err(from_csv)?
            .unwrap_or_default()
            .to_string();
        if id.is_empty() {
            return Err(parse_err(path, line, "id is empty".into()));
        }
        if goals.iter().any(|g| g.id == id) {
            return Err(parse_err(
                path,
                line,
                format!("goal id {id:?} appears twice"),
            ));
        }
        let mut p = DVec3::ZERO;
        for (k, name) in ["x", "y", "z"].iter().enumerate().take(dim) {
            p[k] = rec.required_number(k + 1, name).map_err(from_csv)?;
        }
        goals.push(Goal { id, position: p });
    }
    if goals.len() < 2 {
        return Err(EvalError::Invalid {
            path: path.to_path_buf(),
            reason: format!(
                "needs at least 2 goals to predict among, has {}",
                goals.len()
            ),
        });
    }
    if goals.len() > MAX_GOALS {
        return Err(EvalError::Invalid {
            path: path.to_path_buf(),
            reason: format!(
                "has {} goals, at most {MAX_GOALS} are supported",
                goals.len()
            ),
        });
    }
    Ok(GoalSet { dim, goals })
}

/// Loads TRAJ.csv: `traj,t,x,y[,z],goal` with the same dimension as `goals`. Rows of one
/// trajectory must be contiguous with strictly increasing t; every goal id must be known.
pub fn load_trajectories(path: &Path, goals: &GoalSet) -> Result<Vec<Trajectory>, EvalError> {
    let mut rdr = table(path)?;
    let h = headers(&rdr);
    let dim = match h.iter().map(String::as_str).collect::<Vec<_>>().as_slice() {
        ["traj", "t", "x", "y", "goal"] => 2,
        ["traj", "t", "x", "y", "z", "goal"] => 3,
        _ => {
            return Err(EvalError::Header {
                path: path.to_path_buf(),
                expected: "traj,t,x,y,goal or traj,t,x,y,z,goal",
                found: h.join(","),
            })
        }
    };
    if dim != goals.dim {
        return Err(EvalError::Dimension {
            what: format!(
                "{} is {dim}-D but the goals are {}-D",
                path.display(),
                goals.dim
            ),
        });
    }
    let known = || {
        goals
            .goals
            .iter()
            .map(|g| g.id.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut out: Vec<Trajectory> = Vec::new();
    let mut seen: HashMap<String, u64> = HashMap::new();
    while let Some(rec) = rdr.next_row().map_err(from_csv)? {
        let line = rec.line();
        let id = rec
            .cell(0, "traj")
            .map_err(from_csv)?
            .unwrap_or_default()
            .to_string();
        let t = rec.required_number(1, "t").map_err(from_csv)?;
        let mut p = DVec3::ZERO;
        for (k, name) in ["x", "y", "z"].iter().enumerate().take(dim) {
            p[k] = rec.required_number(k + 2, name).map_err(from_csv)?;
        }
        let gid = rec
            .cell(dim + 2, "goal")
            .map_err(from_csv)?
            .unwrap_or_default();
        let g = goals.index_of(gid).ok_or_else(|| EvalError::UnknownGoal {
            path: path.to_path_buf(),
            line,
            id: gid.to_string(),
            known: known(),
        })?;
        let continues = out.last().is_some_and(|tr| tr.id == id);
        if !continues {
            if let Some(first) = seen.get(&id) {
                return Err(parse_err(
                    path,
                    line,
                    format!(
                        "rows of trajectory {id:?} are not contiguous (it began on line {first})"
                    ),
                ));
            }
            seen.insert(id.clone(), line);
            out.push(Trajectory {
                id,
                times: Vec::new(),
                positions: Vec::new(),
                goals: Vec::new(),
            });
        }
        let Some(tr) = out.last_mut() else {
            continue;
        };
        if let Some(&prev) = tr.times.last() {
            if t <= prev {
                return Err(parse_err(
                    path,
                    line,
                    format!("t = {t} does not increase (previous sample t = {prev})"),
                ));
            }
        }
        tr.times.push(t);
        tr.positions.push(p);
        tr.goals.push(g);
    }
    if out.is_empty() {
        return Err(EvalError::Invalid {
            path: path.to_path_buf(),
            reason: "holds no trajectories".into(),
        });
    }
    Ok(out)
}

/// Writes GOALS.csv in the goal set's dimension.
pub fn write_goals(path: &Path, goals: &GoalSet) -> Result<(), EvalError> {
    let mut s = String::from(if goals.dim == 3 {
        "id,x,y,z\n"
    } else {
        "id,x,y\n"
    });
    for g in &goals.goals {
        s.push_str(&g.id);
        for k in 0..goals.dim {
            s.push_str(&format!(",{}", g.position[k]));
        }
        s.push('\n');
    }
    std::fs::write(path, s).map_err(io(path))
}

/// Writes TRAJ.csv with goal ids from `goals`.
pub fn write_trajectories(
    path: &Path,
    trajectories: &[Trajectory],
    goals: &GoalSet,
) -> Result<(), EvalError> {
    let mut s = String::from(if goals.dim == 3 {
        "traj,t,x,y,z,goal\n"
    } else {
        "traj,t,x,y,goal\n"
    });
    for tr in trajectories {
        for i in 0..tr.len() {
            s.push_str(&format!("{},{}", tr.id, tr.times[i]));
            for k in 0..goals.dim {
                s.push_str(&format!(",{}", tr.positions[i][k]));
            }
            let gid = goals.goals.get(tr.goals[i]).map_or("?", |g| g.id.as_str());
            s.push_str(&format!(",{gid}\n"));
        }
    }
    std::fs::write(path, s).map_err(io(path))
}
