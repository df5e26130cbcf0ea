//! The `record` stage: hand poses in, demonstrations out. It cuts the stream into one
//! demonstration per approach ([`crate::workflow::segment`]) and rewrites the CSV `learn`
//! reads (atomically) after every finished demonstration, so a crash loses at most the
//! approach in progress.
//!
//! Its sequence policy is stricter than the pipeline's: a repeated or backward pose would be
//! a sample with no time step in a demonstration, so it is refused as invalid (the pipeline
//! only notes them), which is why the stage tracks the sequence itself.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::DVec3;
use ipc_types::{hand_pose_flags, IssueKind, SeqTracker, SeqVerdict, Topic};

use crate::behavior::demos::forward_differences;
use crate::behavior::{write_demos, DemoSet, Demonstration};
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Stage, StageError, WaitFor};
use crate::workflow::segment::{
    SegmentEvent, SegmentMode, SegmentOptions, SegmentState, Segmenter,
};

/// What `record` was asked for.
#[derive(Debug, Clone)]
pub struct RecordOptions {
    pub out: PathBuf,
    pub prefix: String,
    pub mode: SegmentMode,
    pub segment: SegmentOptions,
    pub goal_radius: f64,
    pub any_end: bool,
    /// 3, or 2 to keep x and y only.
    pub dim: usize,
    pub demos: Option<usize>,
    pub duration_s: Option<f64>,
}

const GOALS: usize = 0;
const POSES: usize = 1;

/// The recorder.
pub struct RecordStage {
    opts: RecordOptions,
    goals: Vec<DVec3>,
    set: DemoSet,
    seg: Segmenter,
    seq: SeqTracker,
    origin_ns: Option<u64>,
    accepted: u64,
    tty: bool,
    started: Instant,
    last_status: Instant,
    announced: bool,
}

/// Writes the set to `path` through a temporary file, so readers never see half a file.
fn save(set: &DemoSet, path: &Path) -> Result<(), StageError> {
    let tmp = path.with_extension("csv.tmp");
    let file = std::fs::File::create(&tmp)
        .map_err(|e| StageError::io(format!("creating {}", tmp.display()), e))?;
    write_demos(set, std::io::BufWriter::new(file))
        .map_err(|e| StageError::Refused(format!("writing {}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| StageError::io(format!("writing {}", path.display()), e))
}

impl RecordStage {
    pub fn new(opts: RecordOptions) -> Self {
        let seg = Segmenter::new(opts.segment);
        Self {
            set: DemoSet {
                dim: opts.dim,
                demos: Vec::new(),
                warnings: Vec::new(),
            },
            opts,
            goals: Vec::new(),
            seg,
            seq: SeqTracker::new(),
            origin_ns: None,
            accepted: 0,
            tty: std::io::stderr().is_terminal(),
            started: Instant::now(),
            last_status: Instant::now(),
            announced: false,
        }
    }

    fn note(&self, msg: String) {
        if self.tty {
            eprint!("\r\x1b[2K");
        }
        eprintln!(
            "[{:6.1} s] {msg} · {} recorded",
            self.started.elapsed().as_secs_f64(),
            self.set.demos.len()
        );
    }

    fn done(&self) -> bool {
        self.opts.demos.is_some_and(|n| self.set.demos.len() >= n)
    }

    fn received(&self, report: &ServiceReport) -> u64 {
        self.accepted + report.invalid
    }

    fn on_pose(&mut self, pose: &ipc_types::HandPose, ctx: &mut Ctx) -> Result<(), StageError> {
        let verdict = self.seq.observe_stamped(pose.seq, pose.stamp_ns);
        if !verdict.accepted() {
            let (kind, how) = match verdict {
                SeqVerdict::Repeat => (IssueKind::SeqRepeat, "repeats the last one"),
                _ => (IssueKind::SeqBackwards, "is older than the last one"),
            };
            let detail = format!("HandPose seq {} {how}", pose.seq);
            ctx.refuse(kind, "HandPose", &detail);
            return Ok(());
        }
        self.accepted += 1;
        if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
            return Ok(()); // a gap: the segmenter discards an approach across a long one
        }
        let origin = *self.origin_ns.get_or_insert(pose.stamp_ns);
        let t = pose.stamp_ns.saturating_sub(origin) as f64 * 1e-9;
        let mut p = DVec3::from_array(pose.position);
        if self.opts.dim == 2 {
            p.z = 0.0;
        }
        match self.seg.push(t, p, pose.buttons) {
            Some(SegmentEvent::Finished(s)) => {
                let end = s.positions.last().copied().unwrap_or(p);
                let mask = if self.opts.dim == 2 {
                    DVec3::new(1.0, 1.0, 0.0)
                } else {
                    DVec3::ONE
                };
                let nearest = self
                    .goals
                    .iter()
                    .map(|g| (*g * mask).distance(end))
                    .fold(f64::INFINITY, f64::min);
                if !self.opts.any_end && !self.goals.is_empty() && nearest > self.opts.goal_radius {
                    self.note(format!(
                        "not an approach: ends {nearest:.3} m from the nearest goal (--goal-radius {})",
                        self.opts.goal_radius
                    ));
                    return Ok(());
                }
                let velocities = forward_differences(&s.times, &s.positions);
                let n = s.positions.len();
                let length = s.path_length();
                self.set.demos.push(Demonstration {
                    index: self.set.demos.len(),
                    times: s.times,
                    positions: s.positions,
                    velocities,
                });
                save(&self.set, &self.opts.out)?;
                self.note(format!(
                    "demonstration {}: {n} samples, {length:.3} m, ends at {:.3?}",
                    self.set.demos.len() - 1,
                    end.to_array()
                ));
                if self.done() {
                    ctx.finish();
                }
            }
            Some(SegmentEvent::Discarded(why)) => self.note(format!("discarded: {why}")),
            _ => {}
        }
        Ok(())
    }
}

impl Stage for RecordStage {
    fn role(&self) -> &'static str {
        "record"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::HandPose).waking(),
        ]
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        Vec::new()
    }

    fn start(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        if !self.announced {
            self.announced = true;
            eprintln!(
                "recording hand poses from {}/hand_pose into {} ({}); Ctrl-C to stop",
                self.opts.prefix,
                self.opts.out.display(),
                match self.opts.mode {
                    SegmentMode::Rest {
                        radius, dwell_s, ..
                    } => format!(
                        "an approach ends when the hand rests within {radius} m for {dwell_s} s"
                    ),
                    SegmentMode::Button { bit } =>
                        format!("recording while button bit {bit} is held"),
                }
            );
        }
        self.started = Instant::now();
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        if self.done() {
            return Ok(());
        }
        match (input, msg) {
            (GOALS, Msg::Goals(g)) => {
                self.goals = g
                    .valid_positions()
                    .iter()
                    .map(|p| DVec3::from_array(*p))
                    .collect();
                Ok(())
            }
            (POSES, Msg::Pose(p)) => self.on_pose(p, ctx),
            _ => Ok(()),
        }
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        if self
            .opts
            .duration_s
            .is_some_and(|d| self.started.elapsed().as_secs_f64() >= d)
        {
            ctx.finish();
        }
        if self.tty && self.last_status.elapsed() > Duration::from_millis(200) {
            self.last_status = Instant::now();
            let state = match self.seg.state() {
                SegmentState::Waiting => "waiting for the hand to stop".to_string(),
                SegmentState::Resting => "at rest".to_string(),
                SegmentState::Recording => format!("recording ({} samples)", self.seg.pending()),
            };
            eprint!(
                "\r\x1b[2K{} demonstrations ({} samples) · {state} · {} poses",
                self.set.demos.len(),
                self.set.samples(),
                self.received(ctx.report)
            );
            let _ = std::io::stderr().flush();
        }
        Ok(false)
    }

    fn wait_for(&self, now_ns: u64) -> WaitFor {
        WaitFor::input(POSES).until(now_ns + 50_000_000)
    }

    fn finish(&mut self, report: &mut ServiceReport) -> Result<(), StageError> {
        if let Some(SegmentEvent::Discarded(why)) = self.seg.finish() {
            self.note(format!("discarded: {why}"));
        }
        if self.tty {
            eprint!("\r\x1b[2K");
        }
        if report.invalid > 0 {
            eprintln!(
                "{} invalid poses ignored; the first: {}",
                report.invalid,
                report.first_invalid.clone().unwrap_or_default()
            );
        }
        if self.set.demos.is_empty() {
            return Err(StageError::Refused(format!(
                "no demonstration recorded from {}/hand_pose ({} poses received); nothing written",
                self.opts.prefix,
                self.received(report)
            )));
        }
        save(&self.set, &self.opts.out)?;
        eprintln!(
            "wrote {} demonstrations ({} samples) to {}",
            self.set.demos.len(),
            self.set.samples(),
            self.opts.out.display()
        );
        Ok(())
    }
}
