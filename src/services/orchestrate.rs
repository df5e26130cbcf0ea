//! `run`, the main job: the four services as child processes of this same binary, started in
//! dependency order and stopped in pipeline order (so each drains what the previous one
//! sent) by the [`super::supervisor`], and their reports combined into one.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::{Deserialize, Serialize};

use super::actuate::ActuateFigures;
use super::blend::BlendFigures;
use super::config::PipelineConfig;
use super::infer::InferFigures;
use super::memory::{RssFigures, RssSampler};
use super::supervisor::Services;
use crate::eval::metrics::{lags_of_runs, FOLLOW_STEPS};
use crate::runtime::report::{goal_at, issue_line, latency_table, GoalSegment, ServiceReport};
use crate::runtime::StopToken;

/// Roles in start order: readers first, the publisher last.
const ROLES: [&str; 4] = ["actuate", "blend", "infer", "publish"];

/// Which part of the pipeline one host runs: all of it, or one side of a two-host split
/// (the bridge joins the two over Zenoh, feature `zenoh`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Whole,
    /// The operator station: the publisher and the bridge.
    Operator,
    /// The robot PC: the bridge, infer, blend and actuate.
    Robot,
    /// Publish, infer and blend: another process is the robot, in actuate's place (PyBullet's
    /// Panda, [`super::pybullet_robot`]), started and stopped by the caller. The summary has
    /// no actuator's figures.
    ExternalRobot,
}

impl Part {
    /// The roles of this part in start order (readers first).
    fn roles(self) -> &'static [&'static str] {
        match self {
            Part::Whole => &ROLES,
            Part::Operator => &["bridge", "publish"],
            Part::Robot => &["actuate", "blend", "infer", "bridge"],
            Part::ExternalRobot => &["blend", "infer", "publish"],
        }
    }
}
/// Four percentiles of a stage, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

/// How well the commands named the goal the simulated user was heading for.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Fraction of commanded poses whose goal was the true one (`None` without ground truth).
    pub accuracy: Option<f64>,
    /// Goal id named by the last command.
    pub final_goal: Option<u32>,
    /// The true goal at the last pose.
    pub true_final_goal: Option<u32>,
    /// For each change of mind (one goal to another, not the start of an approach): seq of
    /// the change and the seq from which the commands named the new goal and held it for
    /// `eval::metrics::FOLLOW_STEPS` poses (or to the next change), `None` when they never
    /// did: the offline evaluation's definition.
    pub switches: Vec<Switch>,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Switch {
    pub at_seq: u64,
    pub goal_id: u32,
    pub followed_at_seq: Option<u64>,
}

/// The combined report of a run (what `run --json` prints).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub poses_published: u64,
    pub commands_received: u64,
    pub lost: u64,
    pub out_of_order: u64,
    pub latency_us: BTreeMap<String, Percentiles>,
    pub budget_misses: BTreeMap<String, u64>,
    pub prediction: Prediction,
    /// The configured wait mode (`auto` resolves per service, see `scheduling`).
    pub wait: String,
    /// What each service settled on: wait strategy and real-time priority.
    #[serde(default)]
    pub scheduling: BTreeMap<String, String>,
    pub rate_hz: f64,
    pub method: String,
    pub goals: usize,
    /// Poses infer observed but skipped on overrun.
    pub skipped: u64,
    /// Commands that passed the user through because no fresh intent answered their pose.
    pub stale_commands: u64,
    pub assisted_commands: u64,
    pub safe_stops: u64,
    /// actuate's robot: tracking, limits, workspace clips, stops.
    #[serde(default)]
    pub robot: Option<super::robot_report::RobotReport>,
    /// infer's online adaptation, when on.
    #[serde(default)]
    pub adaptation: Option<super::adaptation::AdaptationReport>,
    pub invalid_messages: u64,
    /// Bad or unusual input per kind, summed over the services (see `ipc_types::IssueKind`).
    #[serde(default)]
    pub input_issues: BTreeMap<String, u64>,
    /// The first refused message per service, with the reason.
    pub invalid_reasons: BTreeMap<String, String>,
    pub seconds: f64,
    /// CPU time the four services used together, s (user + system).
    pub cpu_seconds: f64,
    /// The full per-stage summaries (with budgets).
    pub stages: BTreeMap<String, crate::runtime::latency::LatencySummary>,
    /// How each reader's input found it waiting (see [`crate::runtime::wait::WaitStats`]).
    #[serde(default)]
    pub wait_stats: BTreeMap<String, crate::runtime::wait::WaitStats>,
    /// Resident memory per service over the run.
    #[serde(default)]
    pub memory: BTreeMap<String, RssFigures>,
    /// The robot side of a two-host run: what the link may add to the stages measured since
    /// capture, µs (`[bridge] link_budget_us`, included in their budgets).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link_budget_us: Option<f64>,
}

fn prediction(
    truth: &[GoalSegment],
    predicted: &[GoalSegment],
    range: Option<(u64, u64)>,
) -> Prediction {
    let final_goal = predicted.last().map(|s| s.goal_id);
    let Some((first, last)) = range else {
        return Prediction {
            accuracy: None,
            final_goal,
            true_final_goal: truth.last().map(|s| s.goal_id),
            switches: vec![],
        };
    };
    let mut hits = 0u64;
    let mut known = 0u64;
    if !truth.is_empty() {
        for seq in first..=last {
            // Between approaches the user intends nothing: not scored.
            if let (Some(t), Some(p)) = (
                goal_at(truth, seq).filter(|&t| t != ipc_types::NONE),
                goal_at(predicted, seq),
            ) {
                known += 1;
                hits += u64::from(t == p);
            }
        }
    }
    // Changes of mind, scored as the offline evaluation scores them (`eval::metrics`), on
    // the services' goal segments within the run's poses.
    let len = (last - first + 1) as usize;
    let within = |segments: &[GoalSegment]| -> Vec<(usize, u32)> {
        let mut runs: Vec<(usize, u32)> = Vec::new();
        if let Some(g) = goal_at(segments, first) {
            runs.push((0, g));
        }
        for s in segments
            .iter()
            .filter(|s| s.from_seq > first && s.from_seq <= last)
        {
            runs.push(((s.from_seq - first) as usize, s.goal_id));
        }
        runs.dedup_by_key(|r| r.1);
        runs
    };
    let labels = within(truth);
    let guesses: Vec<(usize, Option<u32>)> = within(predicted)
        .into_iter()
        .map(|(i, g)| (i, Some(g)))
        .collect();
    let lags = lags_of_runs(&labels, &guesses, len, FOLLOW_STEPS);
    let switches = labels
        .windows(2)
        .zip(lags)
        // Between approaches the user intends nothing: no change of mind to follow.
        .filter(|(w, _)| w[0].1 != ipc_types::NONE && w[1].1 != ipc_types::NONE)
        .map(|(w, lag)| {
            let at_seq = first + w[1].0 as u64;
            Switch {
                at_seq,
                goal_id: w[1].1,
                followed_at_seq: lag.map(|l| at_seq + l as u64),
            }
        })
        .collect();
    Prediction {
        accuracy: (known > 0).then(|| hits as f64 / known as f64),
        final_goal,
        true_final_goal: goal_at(truth, last),
        switches,
    }
}

/// Combines the four reports; a stage's figures that do not read back as its own type (a
/// report from another build) are refused with the role named.
pub fn summarize(
    cfg: &PipelineConfig,
    reports: &BTreeMap<String, ServiceReport>,
    seconds: f64,
) -> anyhow::Result<RunSummary> {
    let empty = ServiceReport::default();
    let get = |r: &str| reports.get(r).unwrap_or(&empty);
    let (publish, infer, blend, actuate) =
        (get("publish"), get("infer"), get("blend"), get("actuate"));
    let infer_f: InferFigures = infer.figures()?;
    let blend_f: BlendFigures = blend.figures()?;
    let actuate_f: ActuateFigures = actuate.figures()?;
    let mut stages = BTreeMap::new();
    for r in [infer, blend, actuate] {
        for (k, v) in &r.latency {
            stages.insert(k.clone(), *v);
        }
    }
    let latency_us = stages
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                Percentiles {
                    p50: v.p50,
                    p99: v.p99,
                    p999: v.p999,
                    max: v.max,
                },
            )
        })
        .collect();
    let budget_misses = stages.iter().map(|(k, v)| (k.clone(), v.misses)).collect();
    // Scored only as far as both goal records reach.
    let recorded_until = [publish.goals_truncated_at, actuate.goals_truncated_at]
        .into_iter()
        .flatten()
        .min();
    let range = actuate
        .first_seq
        .zip(actuate.last_seq)
        .map(|(first, last)| {
            (
                first,
                recorded_until.map_or(last, |t| last.min(t.saturating_sub(1))),
            )
        })
        .filter(|(first, last)| first <= last);
    Ok(RunSummary {
        poses_published: publish.sent,
        commands_received: actuate.received,
        lost: publish.sent.saturating_sub(actuate.received),
        out_of_order: actuate.out_of_order,
        latency_us,
        budget_misses,
        prediction: prediction(&publish.goals, &actuate.goals, range),
        wait: cfg.wait.mode.to_string(),
        scheduling: reports
            .iter()
            .filter(|(_, r)| !r.scheduling.is_empty())
            .map(|(role, r)| (role.clone(), r.scheduling.clone()))
            .collect(),
        rate_hz: cfg.rate_hz,
        method: cfg.infer.method.clone(),
        goals: cfg.publish.goal_count,
        skipped: infer_f.skipped,
        stale_commands: blend_f.stale,
        assisted_commands: blend_f.assisted,
        safe_stops: actuate_f.safe_stops,
        robot: actuate_f.robot,
        adaptation: infer_f.adaptation,
        invalid_messages: publish.invalid + infer.invalid + blend.invalid + actuate.invalid,
        input_issues: reports.values().flat_map(|r| r.issues.iter()).fold(
            BTreeMap::new(),
            |mut sum, (k, n)| {
                *sum.entry(k.clone()).or_insert(0) += n;
                sum
            },
        ),
        invalid_reasons: reports
            .iter()
            .filter_map(|(role, r)| r.first_invalid.clone().map(|e| (role.clone(), e)))
            .collect(),
        seconds,
        cpu_seconds: 0.0,
        stages,
        memory: BTreeMap::new(),
        link_budget_us: None,
        wait_stats: [("infer", infer), ("blend", blend), ("actuate", actuate)]
            .into_iter()
            .filter(|(_, r)| r.wait.total() > 0)
            .map(|(role, r)| (role.to_string(), r.wait))
            .collect(),
    })
}

impl RunSummary {
    /// The configured mode and what the services made of it, e.g. `auto → hybrid, SCHED_FIFO
    /// 50`, or one entry per service when they differ.
    fn wait_settled(&self) -> String {
        let mut settled: Vec<&String> = self.scheduling.values().collect();
        settled.dedup();
        match settled.as_slice() {
            [] => self.wait.clone(),
            [one] => format!("{} → {one}", self.wait),
            _ => {
                let each: Vec<String> = self
                    .scheduling
                    .iter()
                    .map(|(role, s)| format!("{role}: {s}"))
                    .collect();
                format!("{} → {}", self.wait, each.join("; "))
            }
        }
    }

    /// The human-readable report: counts, latency table, how the prediction followed.
    pub fn text(&self) -> String {
        let mut s = format!(
            "pipeline: {} poses at {} Hz, wait {}, method {}, {} goals, {:.1} s, CPU {:.2} s ({:.0} % of one core)\n",
            self.poses_published, self.rate_hz, self.wait_settled(), self.method, self.goals, self.seconds,
            self.cpu_seconds, 100.0 * self.cpu_seconds / self.seconds.max(1e-9)
        );
        s += &format!(
            "  commands received {}, lost {}, out of order {}, skipped by infer {}, stale intents {}, assisted {}, safe stops {}, invalid {}\n",
            self.commands_received, self.lost, self.out_of_order, self.skipped,
            self.stale_commands, self.assisted_commands, self.safe_stops, self.invalid_messages
        );
        s += &issue_line(&self.input_issues);
        if let Some(r) = &self.robot {
            s += &r.table();
        }
        if let Some(a) = &self.adaptation {
            s += &format!(
                "  adaptation: model v{} from {} approaches; {} refits (median {:.2} s, max {:.2} s), {} refused{}; {} observations dropped\n",
                a.model_version, a.approaches, a.refits, a.refit_median_s, a.refit_max_s, a.refused,
                a.first_refusal.as_ref().map_or(String::new(), |r| format!(" (first: {r})")),
                a.dropped_observations
            );
            if let Some(d) = a.inference_during_refits.filter(|d| d.count > 0) {
                s += &format!(
                    "  inference during refits: {} steps, p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs; budget {} µs at p{}: {}\n",
                    d.count,
                    d.p50,
                    d.p99,
                    d.max,
                    d.budget_us,
                    d.budget_percentile,
                    if d.budget_met { "met" } else { "MISSED" }
                );
            }
        }
        for (role, reason) in &self.invalid_reasons {
            s += &format!("  {role} refused a message: {reason}\n");
        }
        for (role, w) in &self.wait_stats {
            s += &format!("  {role}: inputs found {w}\n");
        }
        if !self.memory.is_empty() {
            s += "  RSS KiB (start → end, peak):";
            for (role, m) in &self.memory {
                s += &format!(
                    " {role} {} → {} ({:+}), {};",
                    m.start_kib,
                    m.end_kib,
                    m.growth_kib(),
                    m.peak_kib
                );
            }
            s.pop();
            s += "\n";
        }
        if let Some(link) = self.link_budget_us {
            s += &format!(
                "  {} span the link from the operator's host: their budgets include {link} µs for it ([bridge] link_budget_us)\n",
                CAPTURE_STAGES.join(" and ")
            );
        }
        s += &latency_table(self.stages.iter());
        let p = &self.prediction;
        let t = |seq: u64| seq as f64 / self.rate_hz;
        s += "prediction:\n";
        match p.accuracy {
            Some(a) => {
                s += &format!(
                    "  accuracy {:.1} % of commanded poses named the true goal\n",
                    100.0 * a
                )
            }
            None => s += "  no ground truth (replayed input)\n",
        }
        for sw in &p.switches {
            s += &match sw.followed_at_seq {
                Some(f) => format!(
                    "  the user turned to goal {} at {:.2} s (pose {}); the prediction followed at {:.2} s (+{:.2} s)\n",
                    sw.goal_id, t(sw.at_seq), sw.at_seq, t(f), t(f.saturating_sub(sw.at_seq))
                ),
                None => format!(
                    "  the user turned to goal {} at {:.2} s (pose {}); the prediction did not follow\n",
                    sw.goal_id, t(sw.at_seq), sw.at_seq
                ),
            };
        }
        let name = |g: Option<u32>| g.map_or("none".to_string(), |g| g.to_string());
        s += &format!(
            "  final prediction: goal {} (true goal {})\n",
            name(p.final_goal),
            name(p.true_final_goal)
        );
        s
    }
}

/// CPU time (user + system) of all waited-for children of this process so far, s.
fn children_cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct we own.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

/// Runs the pipeline until the publisher has sent `cfg.publish.poses` poses (or Ctrl-C) and
/// returns the combined report. The services are this same binary.
pub fn run(cfg: &PipelineConfig, stop: &StopToken) -> anyhow::Result<RunSummary> {
    let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
    run_with(cfg, &exe, stop)
}

/// As [`run`], with the services started from the `shared-intent` binary at `exe` (for
/// benchmarks and tests that are not that binary).
pub fn run_with(cfg: &PipelineConfig, exe: &Path, stop: &StopToken) -> anyhow::Result<RunSummary> {
    run_part(cfg, exe, stop, Part::Whole, None)
}

/// As [`run_with`], for one `part` of the pipeline. With a publisher (the whole pipeline,
/// the operator side) the run lasts as long as it publishes; the robot side, which has none,
/// runs for `duration` (or until `stop`).
pub fn run_part(
    cfg: &PipelineConfig,
    exe: &Path,
    stop: &StopToken,
    part: Part,
    duration: Option<Duration>,
) -> anyhow::Result<RunSummary> {
    let cpu_before = children_cpu_seconds();
    let link_budget_us = (part == Part::Robot).then_some(cfg.bridge.link_budget_us);
    let cfg = &match link_budget_us {
        Some(link) => with_link_budget(cfg, link),
        None => cfg.clone(),
    };
    let mut services = Services::start(exe, cfg, part.roles(), "run")?;
    let started = Instant::now();
    let mut memory = RssSampler::new(started);
    let until = duration.map(|d| started + d);
    // (On an error `services` is dropped, which stops those still running.)
    supervise(&mut services, &mut memory, stop, part, until)?;
    let seconds = started.elapsed().as_secs_f64();
    let mut reports = BTreeMap::new();
    for &role in part.roles() {
        if role == "bridge" {
            // Its report has both directions and the link; the bridge printed its summary.
            continue;
        }
        reports.insert(role.to_string(), services.report(role)?);
    }
    let mut summary = summarize(cfg, &reports, seconds)?;
    summary.cpu_seconds = children_cpu_seconds() - cpu_before;
    summary.memory = memory.figures();
    summary.link_budget_us = link_budget_us;
    Ok(summary)
}

/// The latencies measured since a pose's capture: on the robot side of a two-host run they
/// include the hop from the operator's host (its stamps are carried onto this host's clock,
/// see the Zenoh crate's `link_clock`).
const CAPTURE_STAGES: [&str; 2] = ["pose_to_infer", "end_to_end"];

/// `cfg` with the link's allowance added to the budgets of [`CAPTURE_STAGES`], so a two-host
/// run flags the pipeline's own misses, not the network hop's.
fn with_link_budget(cfg: &PipelineConfig, link_us: f64) -> PipelineConfig {
    let mut c = cfg.clone();
    c.budgets.pose_to_infer.value_us += link_us;
    c.budgets.end_to_end.value_us += link_us;
    c
}

/// Waits out the run: until the publisher is done (or, without one, the time is up or a
/// stop is asked), any other service ending early being a failure; then stops the rest.
fn supervise(
    services: &mut Services,
    memory: &mut RssSampler,
    stop: &StopToken,
    part: Part,
    until: Option<Instant>,
) -> anyhow::Result<()> {
    let roles = part.roles();
    let has_publisher = roles.contains(&"publish");
    let children = services.children();
    loop {
        memory.tick(Instant::now(), children.pids());
        if has_publisher {
            if stop.requested() {
                children.signal("publish", libc::SIGTERM);
            }
            if let Some(status) = children.try_wait("publish")? {
                if !status.success() {
                    bail!("the publish service failed ({status})");
                }
                break;
            }
        } else if stop.requested() || until.is_some_and(|u| Instant::now() >= u) {
            break;
        }
        for &role in roles.iter().filter(|&&r| r != "publish") {
            if let Some(status) = children.try_wait(role)? {
                bail!("the {role} service exited early ({status})");
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    memory.sample(Instant::now(), children.pids());
    services.stop_in_order()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seg(from_seq: u64, goal_id: u32) -> GoalSegment {
        GoalSegment { from_seq, goal_id }
    }

    #[test]
    fn prediction_accuracy_and_switch() {
        let truth = [seg(0, 0), seg(100, 1)];
        let predicted = [seg(0, 1), seg(10, 0), seg(120, 1)];
        let p = prediction(&truth, &predicted, Some((0, 199)));
        // Wrong on 0..10 and 100..120: 30 of 200.
        assert!((p.accuracy.unwrap() - 170.0 / 200.0).abs() < 1e-12);
        assert_eq!(p.final_goal, Some(1));
        assert_eq!(p.true_final_goal, Some(1));
        assert_eq!(p.switches.len(), 1);
        assert_eq!(p.switches[0].followed_at_seq, Some(120));
        // A flicker shorter than FOLLOW_STEPS poses is not following.
        let flicker = [seg(0, 0), seg(105, 1), seg(108, 0), seg(150, 1)];
        let p = prediction(&truth, &flicker, Some((0, 199)));
        assert_eq!(p.switches[0].followed_at_seq, Some(150));
        let never = prediction(&truth, &[seg(0, 0)], Some((0, 199)));
        assert_eq!(never.switches[0].followed_at_seq, None);
        let none = prediction(&[], &predicted, Some((0, 199)));
        assert_eq!(none.accuracy, None);
    }
}
