//! The `monitor` stage: a live view of a running pipeline. It reads `PREFIX/intent`,
//! `PREFIX/command` and `PREFIX/goals` (read-only: the pipeline does not notice it) and
//! redraws a frame a few times a second.

use std::io::{IsTerminal, Write};
use std::time::{Duration, Instant};

use ipc_types::{command_flags, intent_flags, Command, Intent, Topic, NONE};

use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Stage, StageError, WaitFor};
use crate::workflow::monitor_view::{CommandView, IntentView, MonitorState};

/// What `monitor` was asked for.
#[derive(Debug, Clone)]
pub struct MonitorOptions {
    pub prefix: String,
    pub refresh_hz: f64,
    /// One frame once a warm intent and a command arrived, then stop.
    pub once: bool,
    pub duration_s: Option<f64>,
    pub width: usize,
}

const GOALS: usize = 0;
const INTENTS: usize = 1;
const COMMANDS: usize = 2;

/// The monitor.
pub struct MonitorStage {
    opts: MonitorOptions,
    state: MonitorState,
    tty: bool,
    period: Duration,
    limit: Option<Duration>,
    started: Instant,
    next_frame: Instant,
    at_frame: (u64, u64, Instant),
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
        model_version: i.model_version,
        model_approaches: i.model_approaches,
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

impl MonitorStage {
    pub fn new(opts: MonitorOptions) -> Self {
        let now = Instant::now();
        let period = Duration::from_secs_f64(1.0 / opts.refresh_hz);
        Self {
            state: MonitorState::new(&opts.prefix),
            tty: std::io::stdout().is_terminal() && !opts.once,
            period,
            limit: opts
                .duration_s
                .map(Duration::from_secs_f64)
                .or(opts.once.then_some(Duration::from_secs(10))),
            started: now,
            next_frame: now + period,
            at_frame: (0, 0, now),
            opts,
        }
    }

    fn write(&self, frame: &str, clear: bool) -> Result<(), StageError> {
        let mut out = std::io::stdout().lock();
        let r = if clear {
            write!(out, "\x1b[H\x1b[2J{frame}").and_then(|()| out.flush())
        } else {
            writeln!(out, "{frame}")
        };
        r.map_err(|e| StageError::io("writing to stdout", e))
    }

    /// One round's drawing; `stopping`: the run ends after it.
    fn frame(&mut self, stopping: bool, ctx: &mut Ctx) -> Result<(), StageError> {
        let now = Instant::now();
        self.state.elapsed_s = (now - self.started).as_secs_f64();
        let timed_out = self.limit.is_some_and(|l| now - self.started >= l);
        let stopping = stopping || timed_out;
        if self.opts.once {
            let warm = self
                .state
                .intent
                .as_ref()
                .is_some_and(|i| !i.warming_up && !i.no_goals);
            let seen = self.state.intent.is_some() && self.state.command.is_some();
            // Wait for a full window over a known goal set (a warming-up or goal-less
            // posterior says little), but show what there is when time runs out.
            if seen && (warm || stopping) {
                self.write(&self.state.render(self.opts.width), false)?;
                ctx.finish();
                return Ok(());
            }
            if stopping {
                return Err(StageError::Refused(format!(
                    "no intent and command arrived on {p}/intent and {p}/command within {:.1} s (is a pipeline with prefix {p} running?)",
                    self.state.elapsed_s,
                    p = self.opts.prefix
                )));
            }
            return Ok(());
        }
        if now >= self.next_frame || stopping {
            let (intents, commands, at) = self.at_frame;
            let dt = (now - at).as_secs_f64().max(1e-9);
            self.state.intent_rate = (self.state.intents - intents) as f64 / dt;
            self.state.command_rate = (self.state.commands - commands) as f64 / dt;
            self.at_frame = (self.state.intents, self.state.commands, now);
            self.next_frame = now + self.period;
            let frame = self.state.render(self.opts.width);
            if self.tty {
                self.write(&frame, true)?;
            } else if stopping {
                self.write(&frame, false)?;
            }
        }
        if stopping {
            ctx.finish();
        }
        Ok(())
    }
}

impl Stage for MonitorStage {
    fn role(&self) -> &'static str {
        "monitor"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::Intent).waking(),
            InputSpec::side(Topic::Command),
        ]
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        Vec::new()
    }

    fn start(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        self.started = Instant::now();
        self.next_frame = self.started + self.period;
        self.at_frame = (0, 0, self.started);
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, _ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(g)) => {
                let n = (g.count as usize).min(g.ids.len());
                self.state.goals = g.ids[..n]
                    .iter()
                    .copied()
                    .zip(g.valid_positions().iter().copied())
                    .collect();
            }
            (INTENTS, Msg::Intent(i)) => {
                self.state.intents += 1;
                self.state.stages[0].record(i.stamp_ns, i.sent_ns);
                self.state.intent = Some(intent_view(i));
            }
            (COMMANDS, Msg::Command(c)) => {
                self.state.commands += 1;
                self.state.stages[1].record(c.stamp_ns, c.sent_ns);
                self.state.command = Some(command_view(c));
            }
            _ => {}
        }
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        self.state.invalid = ctx.report.invalid;
        self.frame(false, ctx)?;
        Ok(false)
    }

    fn wait_for(&self, now_ns: u64) -> WaitFor {
        let to_frame = self.next_frame.saturating_duration_since(Instant::now());
        let wait = Duration::from_millis(20).min(self.period).min(to_frame);
        WaitFor::input(INTENTS).until(now_ns + wait.as_nanos() as u64)
    }

    fn on_stop(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.frame(true, ctx)
    }

    fn finish(&mut self, _report: &mut ServiceReport) -> Result<(), StageError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_intent_view_carries_the_model_that_answered() {
        let mut i = Intent {
            seq: 5,
            count: 2,
            best: 1,
            confidence: 0.5,
            flags: intent_flags::WARMING_UP,
            model_version: 3,
            model_approaches: 12,
            ..Intent::default()
        };
        i.probabilities[..2].copy_from_slice(&[0.25, 0.75]);
        let v = intent_view(&i);
        assert_eq!((v.model_version, v.model_approaches), (3, 12));
        assert_eq!((v.seq, v.best), (5, Some(1)));
        assert_eq!(v.probabilities, vec![0.25, 0.75]);
        assert!(v.warming_up && !v.no_goals);
        let none = intent_view(&Intent::default());
        assert_eq!(
            (none.model_version, none.model_approaches, none.best),
            (0, 0, None)
        );
    }
}
