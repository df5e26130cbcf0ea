//! The study's figures: per profile, scene and condition, each metric over the trials with
//! its 95 % interval (Wilson for rates, Student's t for means; time, path, effort and
//! submovements over the successful trials), the time and effort of each trial paired with
//! the same trial unassisted, and the claims of the issue checked on them.

use glam::DVec3;
use serde::Serialize;

use super::meter::TrialResult;
use super::{Condition, DetectorScope};
use crate::intent::Method;

/// A figure over trials with its 95 % confidence interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
    /// Trials it was computed over.
    pub n: usize,
}

/// Two-sided 97.5 % quantiles of Student's t for 1..=30 degrees of freedom.
const T975: [f64; 30] = [
    12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
    2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
    2.052, 2.048, 2.045, 2.042,
];

impl Interval {
    const EMPTY: Interval = Interval {
        mean: f64::NAN,
        lo: f64::NAN,
        hi: f64::NAN,
        n: 0,
    };

    /// Mean ± t·s/√n (Student's t; a single value is its own interval).
    pub fn of_mean(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self::EMPTY;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Self {
                mean,
                lo: mean,
                hi: mean,
                n,
            };
        }
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let t = T975.get(n - 2).copied().unwrap_or(1.96);
        let h = t * (var / n as f64).sqrt();
        Self {
            mean,
            lo: mean - h,
            hi: mean + h,
            n,
        }
    }

    /// A proportion with Wilson's score interval (sensible at 0 and 1, unlike mean ± 1.96 s).
    pub fn of_rate(hits: usize, n: usize) -> Self {
        if n == 0 {
            return Self::EMPTY;
        }
        let z: f64 = 1.96;
        let nf = n as f64;
        let p = hits as f64 / nf;
        let d = 1.0 + z * z / nf;
        let c = (p + z * z / (2.0 * nf)) / d;
        let h = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / d;
        Self {
            mean: p,
            lo: (c - h).max(0.0),
            hi: (c + h).min(1.0),
            n,
        }
    }
}

/// The figures of one condition in one scene, for one operator.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionReport {
    pub success_rate: Interval,
    /// Over the successful trials.
    pub time_to_goal_s: Interval,
    pub path_m: Interval,
    pub effort_m: Interval,
    pub submovements: Interval,
    pub placement_error_m: Interval,
    pub disagreement_rad: Interval,
    pub wrong_goal_rate: Interval,
    pub mean_alpha: Interval,
    /// Fraction of assisted samples the hand-back gate handed control back in.
    pub handed_back: Interval,
    /// Per trial, the fraction of its steps (until the goal) in which the posterior's best
    /// goal was the operator's; empty without a predictor.
    pub prediction_accuracy: Interval,
    /// Time to goal over the same trial's without assistance, over the trials both
    /// succeeded in (paired by seed).
    pub time_ratio: Interval,
    /// Effort likewise.
    pub effort_ratio: Interval,
    /// Trials in which the robot entered an obstacle (the sphere, not its margin).
    pub collisions: usize,
    /// Steps per trial in which the obstacles' fixture held the command back.
    pub fixture_holds: Interval,
    pub trials: usize,
    #[serde(skip)]
    pub paths: Vec<Vec<DVec3>>,
}

impl ConditionReport {
    /// From the trials, paired one by one with `none` (the same trials unassisted) when
    /// given.
    pub fn from_trials(results: &[TrialResult], none: Option<&[TrialResult]>) -> Self {
        let ok: Vec<&TrialResult> = results.iter().filter(|r| r.success).collect();
        let all: Vec<&TrialResult> = results.iter().collect();
        let of = |f: &dyn Fn(&TrialResult) -> f64, set: &[&TrialResult]| {
            Interval::of_mean(&set.iter().map(|r| f(r)).collect::<Vec<_>>())
        };
        let paired = |f: &dyn Fn(&TrialResult) -> f64| match none {
            Some(base) => Interval::of_mean(
                &results
                    .iter()
                    .zip(base)
                    .filter(|(a, b)| a.success && b.success && f(b) > 0.0)
                    .map(|(a, b)| f(a) / f(b))
                    .collect::<Vec<_>>(),
            ),
            None => Interval::EMPTY,
        };
        Self {
            success_rate: Interval::of_rate(ok.len(), results.len()),
            time_to_goal_s: of(&|r| r.time_to_goal_s, &ok),
            path_m: of(&|r| r.path_m, &ok),
            effort_m: of(&|r| r.effort_m, &ok),
            submovements: of(&|r| r.submovements, &ok),
            placement_error_m: of(&|r| r.placement_error_m, &ok),
            disagreement_rad: of(&|r| r.disagreement_rad, &all),
            wrong_goal_rate: Interval::of_rate(
                results.iter().filter(|r| r.wrong_goal).count(),
                results.len(),
            ),
            mean_alpha: of(&|r| r.mean_alpha, &all),
            handed_back: of(&|r| r.handed_back, &all),
            prediction_accuracy: Interval::of_mean(
                &results
                    .iter()
                    .filter_map(|r| r.prediction_accuracy)
                    .collect::<Vec<_>>(),
            ),
            time_ratio: paired(&|r| r.time_to_goal_s),
            effort_ratio: paired(&|r| r.effort_m),
            collisions: results.iter().filter(|r| r.collided).count(),
            fixture_holds: of(&|r| r.fixture_holds as f64, &all),
            trials: results.len(),
            paths: results.iter().filter_map(|r| r.path.clone()).collect(),
        }
    }
}

/// One scene's results for one operator.
#[derive(Debug, Clone, Serialize)]
pub struct SceneReport {
    pub name: String,
    /// The scene has a known true goal.
    pub known_goal: bool,
    /// Spheres in the scene, the scene whose trials it draws (for an obstacle scene, the
    /// one without them) and whether the fixture held the robot out of them.
    pub obstacles: usize,
    pub trials_of: String,
    pub fixture: bool,
    /// The operator's learned model: its components and the demonstrations it came from.
    pub model_components: usize,
    pub model_demos: usize,
    /// Where the arm stood (`robot` other than the point).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arm_site: Option<super::ArmSite>,
    #[serde(skip)]
    pub goals: Vec<DVec3>,
    /// The final target of each kept path, in order.
    #[serde(skip)]
    pub targets: Vec<DVec3>,
    #[serde(skip)]
    pub conditions: Vec<(Condition, ConditionReport)>,
}

impl SceneReport {
    pub fn condition(&self, c: Condition) -> Option<&ConditionReport> {
        self.conditions
            .iter()
            .find(|(k, _)| *k == c)
            .map(|(_, r)| r)
    }
}

/// One operator profile's results.
#[derive(Debug, Clone)]
pub struct ProfileReport {
    pub name: String,
    pub scenes: Vec<SceneReport>,
}

/// The whole study.
#[derive(Debug, Clone)]
pub struct StudyReport {
    pub profiles: Vec<ProfileReport>,
    pub trials: usize,
    pub seed: u64,
    pub detector_scope: DetectorScope,
    pub hindsight_predictor: Method,
    /// What the `default` condition ran: `run`'s predictor and arbitration.
    pub default_method: Method,
    pub default_arbitration: &'static str,
    /// The robot the operators steered ("point", "panda").
    pub robot: &'static str,
}

/// The scenes with a known goal the claims average over (table-4 is also judged alone).
pub const KNOWN_GOAL_SCENES: [&str; 4] = ["two-bins", "collinear", "unintended-right", "table-4"];

/// One claim of the study and whether the measurement meets it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub profile: String,
    /// The scene, or "known-goal scenes" for the average over [`KNOWN_GOAL_SCENES`].
    pub scene: String,
    pub claim: String,
    pub value: f64,
    pub met: bool,
}

/// The four aggregates a claim is judged on: time and effort ratios, success difference,
/// wrong-goal rate of `default` against `none`.
struct Aggregate {
    time: f64,
    effort: f64,
    success_gain: f64,
    wrong_goal: f64,
}

fn aggregate(scenes: &[&SceneReport]) -> Option<Aggregate> {
    let mut rows = Vec::new();
    for s in scenes {
        let (Some(d), Some(n)) = (
            s.condition(Condition::Default),
            s.condition(Condition::None),
        ) else {
            return None;
        };
        rows.push((d, n));
    }
    if rows.is_empty() {
        return None;
    }
    let m = |f: &dyn Fn(&ConditionReport, &ConditionReport) -> f64| {
        rows.iter().map(|(d, n)| f(d, n)).sum::<f64>() / rows.len() as f64
    };
    Some(Aggregate {
        time: m(&|d, _| d.time_ratio.mean),
        effort: m(&|d, _| d.effort_ratio.mean),
        success_gain: m(&|d, n| d.success_rate.mean - n.success_rate.mean),
        wrong_goal: m(&|d, _| d.wrong_goal_rate.mean),
    })
}

impl StudyReport {
    /// The claims for the `default` condition, evaluated on the measured means.
    pub fn checks(&self) -> Vec<Check> {
        let mut out = Vec::new();
        for p in &self.profiles {
            let mut push = |scene: &str, claim: String, value: f64, met: bool| {
                out.push(Check {
                    profile: p.name.clone(),
                    scene: scene.to_string(),
                    claim,
                    value,
                    met,
                })
            };
            let known: Vec<&SceneReport> = p
                .scenes
                .iter()
                .filter(|s| KNOWN_GOAL_SCENES.contains(&s.name.as_str()))
                .collect();
            let table: Vec<&SceneReport> =
                p.scenes.iter().filter(|s| s.name == "table-4").collect();
            let expert = p.name == "expert";
            let (t_max, e_max) = if expert { (1.02, 1.0) } else { (0.85, 0.75) };
            let groups: [(&str, &[&SceneReport]); 2] =
                [("known-goal scenes", &known[..]), ("table-4", &table[..])];
            for (label, group) in groups {
                if label == "known-goal scenes" && group.len() != KNOWN_GOAL_SCENES.len() {
                    continue;
                }
                let Some(a) = aggregate(group) else { continue };
                push(
                    label,
                    format!("time / none <= {t_max}"),
                    a.time,
                    a.time <= t_max,
                );
                push(
                    label,
                    format!("effort / none <= {e_max}"),
                    a.effort,
                    a.effort <= e_max,
                );
                push(
                    label,
                    "success >= none".into(),
                    a.success_gain,
                    a.success_gain >= 0.0,
                );
                if !expert {
                    push(
                        label,
                        "wrong-goal <= 0.05".into(),
                        a.wrong_goal,
                        a.wrong_goal <= 0.05,
                    );
                }
            }
            for s in p.scenes.iter().filter(|s| s.name == "unknown-goal") {
                let (Some(d), Some(_)) = (
                    s.condition(Condition::Default),
                    s.condition(Condition::None),
                ) else {
                    continue;
                };
                push(
                    &s.name,
                    "success >= 0.95".into(),
                    d.success_rate.mean,
                    d.success_rate.mean >= 0.95,
                );
                let a = aggregate(&[s]).map_or(f64::NAN, |a| a.time);
                push(&s.name, "time / none <= 1.1".into(), a, a <= 1.1);
            }
            // Issue 30: with the fixture, no condition's robot enters an obstacle, and the
            // default assistance succeeds and pulls wrongly as often as without the obstacle
            // (within 3 points, the same trials).
            for s in p.scenes.iter().filter(|s| s.obstacles > 0) {
                let collided: usize = s.conditions.iter().map(|(_, r)| r.collisions).sum();
                if s.fixture {
                    push(
                        &s.name,
                        "collisions = 0 (every condition)".into(),
                        collided as f64,
                        collided == 0,
                    );
                }
                let base = p
                    .scenes
                    .iter()
                    .find(|b| b.name == s.trials_of && b.obstacles == 0);
                let (Some(d), Some(b)) = (
                    s.condition(Condition::Default),
                    base.and_then(|b| b.condition(Condition::Default)),
                ) else {
                    continue;
                };
                let success = d.success_rate.mean - b.success_rate.mean;
                push(
                    &s.name,
                    format!("success vs {} >= -0.03", s.trials_of),
                    success,
                    success >= -0.03 - 1e-12,
                );
                let wrong = d.wrong_goal_rate.mean - b.wrong_goal_rate.mean;
                push(
                    &s.name,
                    format!("wrong-goal vs {} <= 0.03", s.trials_of),
                    wrong,
                    wrong <= 0.03 + 1e-12,
                );
            }
        }
        out
    }

    /// `{"profiles": {P: {"scenes": {S: {"conditions": {C: {...}}, ...}}}}, "checks": [...]}`;
    /// each figure is `{"mean", "lo", "hi", "n"}` (95 % interval over trials).
    pub fn to_json(&self) -> serde_json::Value {
        let mut profiles = serde_json::Map::new();
        for p in &self.profiles {
            let mut scenes = serde_json::Map::new();
            for s in &p.scenes {
                let mut conds = serde_json::Map::new();
                for (c, r) in &s.conditions {
                    conds.insert(
                        c.as_str().to_string(),
                        serde_json::to_value(r).unwrap_or(serde_json::Value::Null),
                    );
                }
                let mut scene = match serde_json::to_value(s) {
                    Ok(serde_json::Value::Object(m)) => m,
                    _ => serde_json::Map::new(),
                };
                scene.insert("conditions".into(), serde_json::Value::Object(conds));
                scene.insert(
                    "goals".into(),
                    serde_json::to_value(s.goals.iter().map(|g| g.to_array()).collect::<Vec<_>>())
                        .unwrap_or(serde_json::Value::Null),
                );
                scenes.insert(s.name.clone(), serde_json::Value::Object(scene));
            }
            profiles.insert(p.name.clone(), serde_json::json!({ "scenes": scenes }));
        }
        serde_json::json!({
            "profiles": profiles,
            "trials": self.trials,
            "seed": self.seed,
            "robot": self.robot,
            "detector_scope": self.detector_scope,
            "hindsight_predictor": self.hindsight_predictor,
            "default": {
                "method": self.default_method.as_str(),
                "arbitration": self.default_arbitration,
            },
            "checks": self.checks(),
        })
    }

    /// The table as printed by `shared-intent study`.
    pub fn table(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let ci = |i: &Interval, p: usize, scale: f64| {
            if i.mean.is_nan() {
                "-".to_string()
            } else {
                format!(
                    "{:.p$} [{:.p$},{:.p$}]",
                    i.mean * scale,
                    i.lo * scale,
                    i.hi * scale,
                    p = p
                )
            }
        };
        if self.robot != "point" {
            let _ = writeln!(
                s,
                "robot: {} (every trial on the arm, within its joint limits)",
                self.robot
            );
            // Every profile runs the same scenes at the same sites.
            let scenes = self.profiles.first().map_or(&[][..], |p| &p.scenes[..]);
            for sc in scenes {
                let Some(a) = sc.arm_site else { continue };
                let _ = writeln!(
                    s,
                    "  {}: home hand at [{:.3}, {:.3}, {:.3}] m, base turned {:.0}°",
                    sc.name,
                    a.centre[0],
                    a.centre[1],
                    a.centre[2],
                    a.yaw.to_degrees()
                );
            }
        }
        let _ = writeln!(
            s,
            "{:<9} {:<17} {:<10} {:>17} {:>17} {:>17} {:>17} {:>17} {:>17} {:>15} {:>17} {:>17} {:>5} {:>5}",
            "operator",
            "scene",
            "condition",
            "success",
            "time to goal s",
            "time / none",
            "effort m",
            "effort / none",
            "submovements",
            "path m",
            "placement mm",
            "wrong-goal",
            "alpha",
            "hndbk"
        );
        let with_obstacles = self
            .profiles
            .iter()
            .any(|p| p.scenes.iter().any(|s| s.obstacles > 0));
        if with_obstacles {
            s.pop();
            let _ = writeln!(s, " {:>5} {:>6}", "coll", "held");
        }
        for p in &self.profiles {
            for sc in &p.scenes {
                for (c, r) in &sc.conditions {
                    let _ = writeln!(
                        s,
                        "{:<9} {:<17} {:<10} {:>17} {:>17} {:>17} {:>17} {:>17} {:>17} {:>15} {:>17} {:>17} {:>5.2} {:>5.2}",
                        p.name,
                        sc.name,
                        c.as_str(),
                        ci(&r.success_rate, 2, 1.0),
                        ci(&r.time_to_goal_s, 2, 1.0),
                        if *c == Condition::None { "-".into() } else { ci(&r.time_ratio, 2, 1.0) },
                        ci(&r.effort_m, 2, 1.0),
                        if *c == Condition::None { "-".into() } else { ci(&r.effort_ratio, 2, 1.0) },
                        ci(&r.submovements, 2, 1.0),
                        ci(&r.path_m, 2, 1.0),
                        ci(&r.placement_error_m, 1, 1000.0),
                        ci(&r.wrong_goal_rate, 2, 1.0),
                        r.mean_alpha.mean,
                        r.handed_back.mean,
                    );
                    if with_obstacles {
                        s.pop();
                        let _ = writeln!(s, " {:>5} {:>6.1}", r.collisions, r.fixture_holds.mean);
                    }
                }
            }
        }
        s
    }

    /// The claims, one line per profile and scene (the claims of one in a row, `·` between).
    pub fn checks_text(&self) -> String {
        let mut s = String::new();
        let mut current: Option<(String, String)> = None;
        for c in self.checks() {
            let key = (c.profile.to_string(), c.scene.to_string());
            let verdict = format!(
                "{}: {:.3} {}",
                c.claim,
                c.value,
                if c.met { "met" } else { "NOT met" }
            );
            if current.as_ref() == Some(&key) {
                s.push_str(&format!(" · {verdict}"));
            } else {
                if current.is_some() {
                    s.push('\n');
                }
                s.push_str(&format!("{:<9} {:<18} default  {verdict}", key.0, key.1));
                current = Some(key);
            }
        }
        if current.is_some() {
            s.push('\n');
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals() {
        let r = Interval::of_rate(0, 10);
        assert_eq!(r.mean, 0.0);
        assert!(r.lo == 0.0 && r.hi > 0.2 && r.hi < 0.35);
        let m = Interval::of_mean(&[1.0, 2.0, 3.0]);
        assert!((m.mean - 2.0).abs() < 1e-12);
        assert!((m.hi - 2.0 - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!(Interval::of_mean(&[]).mean.is_nan());
    }
}
