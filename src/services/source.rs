//! Where the publisher's poses come from: the simulated user, or a CSV replay.

use std::path::Path;

use anyhow::{bail, Context};

/// One pose of a source, with the goal the user is truly heading for when it is known.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SourcePose {
    pub position: [f64; 3],
    /// Index into the goal set (the simulated user knows; a replay does not).
    pub true_goal: Option<u32>,
}

/// A stream of poses sampled at the pipeline rate.
pub trait PoseSource {
    /// The goal set of the scene, metres.
    fn goals(&self) -> &[[f64; 3]];
    /// The next pose; `None` at the end of the stream.
    fn next_pose(&mut self) -> Option<SourcePose>;
    /// Whether the source looks at the robot (an operator in the loop): the publisher then
    /// subscribes to the actuator's robot state and hands each one to
    /// [`PoseSource::on_robot_state`] before the next pose.
    fn wants_robot_state(&self) -> bool {
        false
    }
    /// A (validated) robot state, newest last.
    fn on_robot_state(&mut self, _state: &ipc_types::RobotState) {}
}

/// Reads points from CSV: 2 or 3 numeric columns (x, y[, z]) in metres, or with a header
/// naming columns `x`, `y` and optionally `z` (other columns such as `t` are ignored).
/// Errors name the file and line.
pub fn load_points(path: &Path) -> anyhow::Result<Vec<[f64; 3]>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_points(&text, path)
}

/// As [`load_points`], from text; `path` names the origin in errors.
pub fn parse_points(text: &str, path: &Path) -> anyhow::Result<Vec<[f64; 3]>> {
    let mut cols: Option<(usize, usize, Option<usize>)> = None;
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if cols.is_none() && fields.iter().any(|f| f.parse::<f64>().is_err()) {
            let find = |n: &str| fields.iter().position(|f| f.eq_ignore_ascii_case(n));
            match (find("x"), find("y")) {
                (Some(x), Some(y)) => {
                    cols = Some((x, y, find("z")));
                    continue;
                }
                _ => bail!(
                    "{}:{line_no}: header must name columns x and y (found {line:?})",
                    path.display()
                ),
            }
        }
        let (cx, cy, cz) = *cols.get_or_insert(if fields.len() >= 3 {
            (0, 1, Some(2))
        } else {
            (0, 1, None)
        });
        let get = |c: usize, name: &str| -> anyhow::Result<f64> {
            let f = fields
                .get(c)
                .with_context(|| format!("{}:{line_no}: missing column {name}", path.display()))?;
            let v: f64 = f.parse().with_context(|| {
                format!(
                    "{}:{line_no}: column {name} is not a number: {f:?}",
                    path.display()
                )
            })?;
            if !v.is_finite() {
                bail!("{}:{line_no}: column {name} is not finite", path.display());
            }
            Ok(v)
        };
        let z = match cz {
            Some(c) => get(c, "z")?,
            None => 0.0,
        };
        out.push([get(cx, "x")?, get(cy, "y")?, z]);
    }
    if out.is_empty() {
        bail!("{}: no points", path.display());
    }
    Ok(out)
}

/// Replays recorded positions, one row per period.
pub struct CsvSource {
    goals: Vec<[f64; 3]>,
    rows: Vec<[f64; 3]>,
    next: usize,
}

impl CsvSource {
    pub fn new(rows: Vec<[f64; 3]>, goals: Vec<[f64; 3]>) -> Self {
        Self {
            goals,
            rows,
            next: 0,
        }
    }
}

impl PoseSource for CsvSource {
    fn goals(&self) -> &[[f64; 3]] {
        &self.goals
    }

    fn next_pose(&mut self) -> Option<SourcePose> {
        let p = *self.rows.get(self.next)?;
        self.next += 1;
        Some(SourcePose {
            position: p,
            true_goal: None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_plain_and_headed_csv_and_names_bad_lines() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.csv");
        std::fs::write(&p, "0.1,0.2\n0.3,0.4\n").unwrap();
        assert_eq!(
            load_points(&p).unwrap(),
            vec![[0.1, 0.2, 0.0], [0.3, 0.4, 0.0]]
        );
        std::fs::write(&p, "t,z,x,y\n0,3,1,2\n").unwrap();
        assert_eq!(load_points(&p).unwrap(), vec![[1.0, 2.0, 3.0]]);
        std::fs::write(&p, "x,y,z\n1,2,3\n1,oops,3\n").unwrap();
        let e = load_points(&p).unwrap_err().to_string();
        assert!(e.contains("a.csv:3") && e.contains("column y"), "{e}");
        std::fs::write(&p, "1,2,3\n1,2\n").unwrap();
        assert!(load_points(&p).unwrap_err().to_string().contains(":2"));
        std::fs::write(&p, "").unwrap();
        assert!(load_points(&p).is_err());
    }
}
