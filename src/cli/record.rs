//! `shared-intent record`: demonstrations from a live device. Subscribes to
//! `PREFIX/hand_pose`, cuts the stream into one demonstration per approach
//! ([`crate::workflow::segment`]) and writes the CSV `learn` reads. The file is rewritten
//! (atomically) after every finished demonstration, so a crash loses at most the approach in
//! progress; Ctrl-C ends the recording cleanly.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::Context;
use glam::DVec3;
use ipc_types::{hand_pose_flags, GoalSet, HandPose, Limits, SeqTracker, Topic, DEFAULT_PREFIX};

use crate::behavior::demos::forward_differences;
use crate::behavior::{write_demos, DemoSet, Demonstration};
use crate::services::clock::monotonic_ns;
use crate::services::ports::Ports;
use crate::services::shutdown;
use crate::services::PipelineConfig;
use crate::workflow::segment::{
    SegmentEvent, SegmentMode, SegmentOptions, SegmentState, Segmenter,
};

/// Arguments of `shared-intent record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// Where to write the demonstrations (CSV `demo,t,x,y[,z],vx,vy[,vz]`, metres).
    #[arg(long)]
    pub out: PathBuf,
    /// Service-name prefix of the pipeline whose hand poses to record.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// How approaches are delimited: `rest` (the hand comes to rest at the goal) or
    /// `button` (a device button is held while demonstrating).
    #[arg(long, value_enum, default_value_t = Segmentation::Rest)]
    pub segment: Segmentation,
    /// The button bit of `HandPose.buttons` (with `--segment button`).
    #[arg(long, default_value_t = 0)]
    pub button_bit: u32,
    /// The hand is at rest when it stays within this radius (m) ...
    #[arg(long, default_value_t = 0.01)]
    pub rest_radius: f64,
    /// ... for this long (s).
    #[arg(long, default_value_t = 0.2)]
    pub rest_time: f64,
    /// A sample slower than this (m/s) is a stop (a rest, or where an approach begins).
    #[arg(long, default_value_t = 0.02)]
    pub rest_speed: f64,
    /// Shorter demonstrations (samples) are discarded.
    #[arg(long, default_value_t = 10)]
    pub min_samples: usize,
    /// Demonstrations with a shorter path (m) are discarded.
    #[arg(long, default_value_t = 0.05)]
    pub min_length: f64,
    /// Keep only approaches that end within this distance (m) of a goal of the pipeline's
    /// goal set (`PREFIX/goals`), so returns between approaches are not recorded; without a
    /// goal set every approach is kept.
    #[arg(long, default_value_t = 0.05)]
    pub goal_radius: f64,
    /// Keep approaches wherever they end (ignore the goal set).
    #[arg(long)]
    pub any_end: bool,
    /// Dimension of the written demonstrations: 3, or 2 to keep x and y only.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub dim: u8,
    /// Stop after this many demonstrations.
    #[arg(long)]
    pub demos: Option<usize>,
    /// Stop after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Segmentation {
    Rest,
    Button,
}

/// Writes the set to `path` through a temporary file, so readers never see half a file.
fn save(set: &DemoSet, path: &Path) -> anyhow::Result<()> {
    let tmp = path.with_extension("csv.tmp");
    let file =
        std::fs::File::create(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    write_demos(set, std::io::BufWriter::new(file))
        .with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))
}

pub fn run(args: RecordArgs) -> anyhow::Result<()> {
    let mode = match args.segment {
        Segmentation::Rest => SegmentMode::Rest {
            radius: args.rest_radius,
            dwell_s: args.rest_time,
            speed: args.rest_speed,
        },
        Segmentation::Button => SegmentMode::Button {
            bit: args.button_bit,
        },
    };
    let opts = SegmentOptions {
        mode,
        min_samples: args.min_samples,
        min_length: args.min_length,
        ..SegmentOptions::default()
    };
    opts.validate()
        .map_err(|e| anyhow::anyhow!("invalid option: {e}"))?;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    anyhow::ensure!(args.demos != Some(0), "--demos must be at least 1");
    anyhow::ensure!(
        args.goal_radius.is_finite() && args.goal_radius > 0.0,
        "--goal-radius must be positive, got {}",
        args.goal_radius
    );
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        anyhow::ensure!(
            dir.is_dir(),
            "the directory of --out, {}, does not exist",
            dir.display()
        );
    }

    shutdown::install()?;
    let ports = Ports::new(
        &args.prefix,
        "record",
        PipelineConfig::default().queue_depth,
    )?;
    let poses = ports.subscriber::<HandPose>(Topic::HandPose, true)?;
    let goal_sub = ports.subscriber::<GoalSet>(Topic::Goals, false)?;
    let mut goals: Vec<DVec3> = Vec::new();
    let dim = usize::from(args.dim);
    let mut set = DemoSet {
        dim,
        demos: Vec::new(),
        warnings: Vec::new(),
    };
    let mut seg = Segmenter::new(opts);
    let limits = Limits::default();
    let tty = std::io::stderr().is_terminal();
    let started = Instant::now();
    let mut received = 0u64;
    let mut invalid = 0u64;
    let mut first_invalid: Option<String> = None;
    let mut seq = SeqTracker::new();
    let mut origin_ns: Option<u64> = None;
    let mut last_status = Instant::now();
    let note = |msg: String, set: &DemoSet| {
        if tty {
            eprint!("\r\x1b[2K");
        }
        eprintln!(
            "[{:6.1} s] {msg} · {} recorded",
            started.elapsed().as_secs_f64(),
            set.demos.len()
        );
    };
    eprintln!(
        "recording hand poses from {}/hand_pose into {} ({}); Ctrl-C to stop",
        args.prefix,
        args.out.display(),
        match mode {
            SegmentMode::Rest { .. } => format!(
                "an approach ends when the hand rests within {} m for {} s",
                args.rest_radius, args.rest_time
            ),
            SegmentMode::Button { bit } => format!("recording while button bit {bit} is held"),
        }
    );

    let done = |set: &DemoSet| args.demos.is_some_and(|n| set.demos.len() >= n);
    while !shutdown::requested() && !done(&set) {
        if args
            .duration
            .is_some_and(|d| started.elapsed().as_secs_f64() >= d)
        {
            break;
        }
        poses.wait_event(Duration::from_millis(50))?;
        while let Some(g) = goal_sub.receive()? {
            if g.validate(&limits).is_ok() {
                goals = g
                    .valid_positions()
                    .iter()
                    .map(|p| DVec3::from_array(*p))
                    .collect();
            }
        }
        while let Some(pose) = poses.receive()? {
            received += 1;
            if let Err(e) = pose.validate(monotonic_ns(), &limits) {
                invalid += 1;
                first_invalid.get_or_insert_with(|| e.to_string());
                continue;
            }
            // A repeated or backward pose would be a sample with no time step in the demo.
            let verdict = seq.observe_stamped(pose.seq, pose.stamp_ns);
            if !verdict.accepted() {
                invalid += 1;
                let how = match verdict {
                    ipc_types::SeqVerdict::Repeat => "repeats the last one",
                    _ => "is older than the last one",
                };
                first_invalid.get_or_insert_with(|| format!("HandPose seq {} {how}", pose.seq));
                continue;
            }
            if pose.flags & hand_pose_flags::TRACKING_LOST != 0 {
                continue; // a gap: the segmenter discards an approach across a long one
            }
            let origin = *origin_ns.get_or_insert(pose.stamp_ns);
            let t = pose.stamp_ns.saturating_sub(origin) as f64 * 1e-9;
            let mut p = DVec3::from_array(pose.position);
            if dim == 2 {
                p.z = 0.0;
            }
            match seg.push(t, p, pose.buttons) {
                Some(SegmentEvent::Finished(s)) => {
                    let end = s.positions.last().copied().unwrap_or(p);
                    let mask = if dim == 2 {
                        DVec3::new(1.0, 1.0, 0.0)
                    } else {
                        DVec3::ONE
                    };
                    let nearest = goals
                        .iter()
                        .map(|g| (*g * mask).distance(end))
                        .fold(f64::INFINITY, f64::min);
                    if !args.any_end && !goals.is_empty() && nearest > args.goal_radius {
                        note(
                            format!(
                                "not an approach: ends {nearest:.3} m from the nearest goal (--goal-radius {})",
                                args.goal_radius
                            ),
                            &set,
                        );
                        continue;
                    }
                    let velocities = forward_differences(&s.times, &s.positions);
                    let n = s.positions.len();
                    let length = s.path_length();
                    set.demos.push(Demonstration {
                        index: set.demos.len(),
                        times: s.times,
                        positions: s.positions,
                        velocities,
                    });
                    save(&set, &args.out)?;
                    note(
                        format!(
                            "demonstration {}: {n} samples, {length:.3} m, ends at {:.3?}",
                            set.demos.len() - 1,
                            end.to_array()
                        ),
                        &set,
                    );
                    if done(&set) {
                        break;
                    }
                }
                Some(SegmentEvent::Discarded(why)) => note(format!("discarded: {why}"), &set),
                _ => {}
            }
        }
        if tty && last_status.elapsed() > Duration::from_millis(200) {
            last_status = Instant::now();
            let state = match seg.state() {
                SegmentState::Waiting => "waiting for the hand to stop".to_string(),
                SegmentState::Resting => "at rest".to_string(),
                SegmentState::Recording => format!("recording ({} samples)", seg.pending()),
            };
            eprint!(
                "\r\x1b[2K{} demonstrations ({} samples) · {state} · {received} poses",
                set.demos.len(),
                set.samples()
            );
            let _ = std::io::stderr().flush();
        }
    }
    if let Some(SegmentEvent::Discarded(why)) = seg.finish() {
        note(format!("discarded: {why}"), &set);
    }
    if tty {
        eprint!("\r\x1b[2K");
    }
    if invalid > 0 {
        eprintln!(
            "{invalid} invalid poses ignored; the first: {}",
            first_invalid.unwrap_or_default()
        );
    }
    anyhow::ensure!(
        !set.demos.is_empty(),
        "no demonstration recorded from {}/hand_pose ({received} poses received); nothing written",
        args.prefix
    );
    save(&set, &args.out)?;
    eprintln!(
        "wrote {} demonstrations ({} samples) to {}",
        set.demos.len(),
        set.samples(),
        args.out.display()
    );
    Ok(())
}
