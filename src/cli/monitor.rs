//! `shared-intent monitor`: a live view of a running pipeline in the terminal. Subscribes to
//! `PREFIX/intent`, `PREFIX/command` and `PREFIX/goals` (read-only: the pipeline does not
//! notice it) and redraws a frame a few times a second until Ctrl-C.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use ipc_types::DEFAULT_PREFIX;
use ipc_types::{command_flags, intent_flags, Command, GoalSet, Intent, Limits, Topic, NONE};

use crate::services::clock::monotonic_ns;
use crate::services::ports::Ports;
use crate::services::shutdown;
use crate::services::PipelineConfig;
use crate::workflow::monitor_view::{CommandView, IntentView, MonitorState};

/// Arguments of `shared-intent monitor`.
#[derive(Debug, clap::Args)]
pub struct MonitorArgs {
    /// Service-name prefix of the pipeline to watch.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    /// Redraws per second.
    #[arg(long, default_value_t = 5.0)]
    pub refresh: f64,
    /// Print one frame as soon as a command and an intent from a full window over the goal
    /// set have arrived, then exit (fails if none arrive within --duration, default 10 s).
    #[arg(long)]
    pub once: bool,
    /// Stop after this many seconds (printing the last frame).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Width of the frame in columns [default: $COLUMNS or 100].
    #[arg(long)]
    pub width: Option<usize>,
}

fn intent_view(i: &Intent) -> IntentView {
    let n = (i.count as usize).min(i.probabilities.len());
    IntentView {
        seq: i.seq,
        best: (i.best != NONE).then_some(i.best as usize),
        confidence: i.confidence,
        probabilities: i.probabilities[..n].to_vec(),
        warming_up: i.flags & intent_flags::WARMING_UP != 0,
        no_goals: i.flags & intent_flags::NO_GOALS != 0,
    }
}

fn command_view(c: &Command) -> CommandView {
    let v = c.velocity;
    CommandView {
        seq: c.seq,
        alpha: c.alpha,
        goal_id: (c.goal_id != NONE).then_some(c.goal_id),
        speed: (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt(),
        assisted: c.flags & command_flags::ASSISTED != 0,
        stale: c.flags & command_flags::INTENT_STALE != 0,
        safe_stop: c.flags & command_flags::SAFE_STOP != 0,
    }
}

pub fn run(args: MonitorArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.refresh.is_finite() && args.refresh > 0.0 && args.refresh <= 100.0,
        "--refresh must be in (0, 100] redraws per second, got {}",
        args.refresh
    );
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    let width = args
        .width
        .or_else(|| std::env::var("COLUMNS").ok().and_then(|c| c.parse().ok()))
        .unwrap_or(100);
    shutdown::install()?;
    let ports = Ports::new(
        &args.prefix,
        "monitor",
        PipelineConfig::default().queue_depth,
    )?;
    let intents = ports.subscriber::<Intent>(Topic::Intent, true)?;
    let commands = ports.subscriber::<Command>(Topic::Command, false)?;
    let goals = ports.subscriber::<GoalSet>(Topic::Goals, false)?;
    let limits = Limits::default();
    let mut state = MonitorState::new(&args.prefix);
    let tty = std::io::stdout().is_terminal() && !args.once;
    let period = Duration::from_secs_f64(1.0 / args.refresh);
    let limit = args
        .duration
        .map(Duration::from_secs_f64)
        .or(args.once.then_some(Duration::from_secs(10)));
    let started = Instant::now();
    let mut next_frame = started + period;
    let (mut intents_at_frame, mut commands_at_frame, mut frame_at) = (0u64, 0u64, started);
    let mut out = std::io::stdout().lock();
    loop {
        intents.wait_event(Duration::from_millis(20).min(period))?;
        while let Some(g) = goals.receive()? {
            match g.validate(&limits) {
                Ok(()) => {
                    let n = (g.count as usize).min(g.ids.len());
                    state.goals = g.ids[..n]
                        .iter()
                        .copied()
                        .zip(g.valid_positions().iter().copied())
                        .collect();
                }
                Err(_) => state.invalid += 1,
            }
        }
        while let Some(i) = intents.receive()? {
            let now = monotonic_ns();
            if i.validate(now, &limits).is_err() {
                state.invalid += 1;
                continue;
            }
            state.intents += 1;
            state.stages[0].record(i.stamp_ns, i.sent_ns);
            state.intent = Some(intent_view(&i));
        }
        while let Some(c) = commands.receive()? {
            let now = monotonic_ns();
            if c.validate(now, &limits).is_err() {
                state.invalid += 1;
                continue;
            }
            state.commands += 1;
            state.stages[1].record(c.stamp_ns, c.sent_ns);
            state.command = Some(command_view(&c));
        }
        let now = Instant::now();
        state.elapsed_s = (now - started).as_secs_f64();
        let timed_out = limit.is_some_and(|l| now - started >= l);
        let stopping = shutdown::requested() || timed_out;
        if args.once {
            let warm = state
                .intent
                .as_ref()
                .is_some_and(|i| !i.warming_up && !i.no_goals);
            let seen = state.intent.is_some() && state.command.is_some();
            // Wait for a full window over a known goal set (a warming-up or goal-less
            // posterior says little), but show what there is when time runs out.
            if seen && (warm || stopping) {
                writeln!(out, "{}", state.render(width))?;
                return Ok(());
            }
            if stopping {
                anyhow::bail!(
                    "no intent and command arrived on {p}/intent and {p}/command within {:.1} s (is a pipeline with prefix {p} running?)",
                    state.elapsed_s,
                    p = args.prefix
                );
            }
            continue;
        }
        if now >= next_frame || stopping {
            let dt = (now - frame_at).as_secs_f64().max(1e-9);
            state.intent_rate = (state.intents - intents_at_frame) as f64 / dt;
            state.command_rate = (state.commands - commands_at_frame) as f64 / dt;
            (intents_at_frame, commands_at_frame, frame_at) = (state.intents, state.commands, now);
            next_frame = now + period;
            let frame = state.render(width);
            if tty {
                write!(out, "\x1b[H\x1b[2J{frame}")?;
                out.flush()?;
            } else if stopping {
                writeln!(out, "{frame}")?;
            }
        }
        if stopping {
            return Ok(());
        }
    }
}
