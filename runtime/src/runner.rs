//! The one loop of every stage process.
//!
//! Each round: drain every input in the declared order (validate → the stage's screen →
//! sequence accounting → latency → the input's pacer → [`Stage::on_message`]), fire the
//! deadlines of inputs that fell silent, let the stage [`Stage::process`] the round, send what
//! it queued; with nothing done, stop if asked, else sleep on the input the stage names
//! (with that input's wait strategy) no later than the earliest deadline. A source stage
//! (one with a period) instead ticks at start + n × period, taking what its inputs hold
//! (feedback) just before each tick.
//!
//! Nothing here allocates per message: the outbox and histograms are reserved at start.

use std::time::Duration;

use ipc_types::{Limits, SeqTracker, Topic};

use super::bad_input::BadInput;
use super::clock::{monotonic_ns, sleep_until_ns, tighten_timer_slack};
use super::config::WaitConfig;
use super::latency::StageLatency;
use super::message::Msg;
use super::report::ServiceReport;
use super::stage::{Action, Ctx, InputSpec, Since, Source, Stage, StageError};
use super::stop::StopToken;
use super::transport::{PortId, Received, Transport, TransportError};
use super::wait::{Waiter, Wake, MAX_BLOCK_NS};

/// How the runner runs one stage.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The wait strategy, already settled (never `auto`, see `scheduling::settle`).
    pub wait: WaitConfig,
    /// The nominal input period, the pacers' first estimate, ns.
    pub period_ns: u64,
    /// What the process settled on, for the report (`Scheduling::describe`).
    pub scheduling: String,
    pub limits: Limits,
}

impl RunOptions {
    /// The wait that [`crate::scheduling::settle`] chose for this process, at the nominal
    /// input period `period_ns`: a pipeline service.
    pub fn settled(scheduling: &crate::scheduling::Scheduling, period_ns: u64) -> Self {
        Self {
            wait: scheduling.wait,
            period_ns,
            scheduling: scheduling.describe(),
            limits: Limits::default(),
        }
    }

    /// Blocking on events whatever `wait.mode` says, with `wait`'s other settings: a tool
    /// that must not compete with the pipeline it watches, or a stage whose reader blocks in
    /// its own library (DDS, sockets). `how` names it in the report.
    pub fn on_events(wait: WaitConfig, period_ns: u64, how: &str) -> Self {
        Self {
            wait: WaitConfig {
                mode: crate::config::WaitMode::Event,
                ..wait
            },
            period_ns,
            scheduling: how.to_owned(),
            limits: Limits::default(),
        }
    }

    /// The same, validating inputs against `limits` instead of the contract's defaults.
    pub fn with_limits(mut self, limits: Limits) -> Self {
        self.limits = limits;
        self
    }
}

/// A run that could not go on.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Transport(#[from] TransportError),
    #[error("{role}: {source}")]
    Stage {
        role: &'static str,
        #[source]
        source: StageError,
    },
    #[error("{role}: {detail}")]
    NotReady { role: &'static str, detail: String },
    #[error("{role}: stopped while waiting for {what}")]
    Stopped { role: &'static str, what: String },
}

struct Input {
    spec: InputSpec,
    port: PortId,
    waiter: Option<Waiter>,
    latency: Vec<StageLatency>,
    last_arrival_ns: Option<u64>,
    expired: bool,
    closed: bool,
}

/// One transport port seen as something a [`Waiter`] blocks on.
///
/// Wake-ups of data already taken by polling are consumed here, just before the first block
/// after some progress, not right after the progress: a drain is a system call per waking
/// input, and right after progress is exactly when a spinning stage's next input arrives
/// (the blender drains after the pose and then catches the intent a few µs later). So a
/// block after progress first drains every waking input and returns without blocking; the
/// runner polls once more (a sample that arrived before the drain is found, not lost) and
/// blocks for real on the next call.
struct PortWake<'a, T: Transport> {
    transport: &'a mut T,
    port: PortId,
    /// The waking inputs' ports, and whether any wake-ups of them may be pending.
    wake_ports: &'a [PortId],
    undrained: &'a mut bool,
}

impl<T: Transport> Wake for PortWake<'_, T> {
    #[inline]
    fn can_block(&self) -> bool {
        self.transport.can_block(self.port)
    }

    #[inline]
    fn block(&mut self, timeout: Duration) -> Result<(), TransportError> {
        if *self.undrained {
            for &p in self.wake_ports {
                self.transport.drain_wakeups(p);
            }
            *self.undrained = false;
            return Ok(());
        }
        self.transport.wait(self.port, timeout)
    }
}

/// Outbox slots reserved at start: more than any stage queues in one step.
const OUTBOX: usize = 16;

/// The state of one run: ports, accounting and the stage's report.
struct Run<'a, T: Transport, S: Stage> {
    transport: &'a mut T,
    stage: &'a mut S,
    opts: &'a RunOptions,
    inputs: Vec<Input>,
    outputs: Vec<(Topic, Option<PortId>)>,
    /// counted[o]: a send on output `o` counts as the report's `sent` ([`crate::OutputSpec`]).
    counted: Vec<bool>,
    seq: SeqTracker,
    bad: BadInput,
    report: ServiceReport,
    outbox: Vec<Action>,
    compute: Option<(&'static str, StageLatency)>,
    finished: bool,
    /// Outputs below this index are required; the rest open lazily.
    required: usize,
    /// Optional outputs that could not be opened (warned about once, then dropped).
    failed_optional: Vec<usize>,
    /// The ports of the waking inputs, and whether progress since the last drain may have
    /// left wake-ups of them pending (see [`PortWake`]).
    wake_ports: Vec<PortId>,
    undrained: bool,
}

/// Runs `stage` on `transport` until `stop` is requested (then drains its inputs), its
/// inputs all close, or the stage finishes; returns its report.
pub fn run<T: Transport, S: Stage>(
    transport: &mut T,
    stage: &mut S,
    opts: &RunOptions,
    stop: &StopToken,
) -> Result<ServiceReport, RunError> {
    let mut run = Run::open(transport, stage, opts)?;
    let started = monotonic_ns();
    run.step(started, |s, ctx| s.start(ctx))?;
    run.consume(stop)?;
    run.finish(started)
}

/// Runs `source` on `transport`: waits for its readers, then ticks it every period (its
/// inputs drained before each tick) until `stop`, its last tick, or it finishes; returns its
/// report.
pub fn run_source<T: Transport, S: Source>(
    transport: &mut T,
    source: &mut S,
    opts: &RunOptions,
    stop: &StopToken,
) -> Result<ServiceReport, RunError> {
    let mut run = Run::open(transport, source, opts)?;
    run.step(monotonic_ns(), |s, ctx| s.start(ctx))?;
    let started = run.source(stop)?;
    run.finish(started)
}

impl<'a, T: Transport, S: Stage> Run<'a, T, S> {
    /// Opens the stage's ports and its report.
    fn open(
        transport: &'a mut T,
        stage: &'a mut S,
        opts: &'a RunOptions,
    ) -> Result<Self, RunError> {
        let role = stage.role();
        let mut inputs = Vec::new();
        for spec in stage.inputs() {
            let wake = spec.wake && Waiter::needs_listener(opts.wait.mode);
            let port = transport.subscribe(spec.topic, wake)?;
            inputs.push(Input {
                waiter: spec.wake.then(|| Waiter::new(&opts.wait, opts.period_ns)),
                latency: spec
                    .latency
                    .iter()
                    .map(|l| StageLatency::new(l.budget))
                    .collect(),
                spec,
                port,
                last_arrival_ns: None,
                expired: false,
                closed: false,
            });
        }
        let mut outputs = Vec::new();
        let mut counted = Vec::new();
        for spec in stage.outputs() {
            outputs.push((spec.topic, Some(transport.publish(spec.topic)?)));
            counted.push(spec.counted);
        }
        // Opened on first use (see `Run::output_port`): an output a stage rarely needs adds no
        // port, and no cost to its topic's readers, until then.
        let required = outputs.len();
        for topic in stage.optional_outputs() {
            outputs.push((topic, None));
            counted.push(false);
        }
        let mut report = ServiceReport::new(role);
        report.scheduling = opts.scheduling.clone();
        report.reserve_goals();
        let compute = stage
            .compute_latency()
            .map(|(name, budget)| (name, StageLatency::new(budget)));
        let mut run = Run {
            transport,
            stage,
            opts,
            inputs,
            outputs,
            counted,
            seq: SeqTracker::new(),
            bad: BadInput::new(role),
            report,
            outbox: Vec::with_capacity(OUTBOX),
            compute,
            finished: false,
            required,
            failed_optional: Vec::new(),
            wake_ports: Vec::new(),
            undrained: false,
        };
        run.wake_ports = run
            .inputs
            .iter()
            .filter(|i| i.spec.wake)
            .map(|i| i.port)
            .collect();
        Ok(run)
    }
}

impl<T: Transport, S: Stage> Run<'_, T, S> {
    /// Calls `f` with a context at `now_ns`; what it queues stays queued.
    #[inline]
    fn call<R>(
        &mut self,
        now_ns: u64,
        f: impl FnOnce(&mut S, &mut Ctx) -> Result<R, StageError>,
    ) -> Result<R, RunError> {
        let mut ctx = Ctx {
            now_ns,
            report: &mut self.report,
            outbox: &mut self.outbox,
            bad: &mut self.bad,
            finished: &mut self.finished,
        };
        f(self.stage, &mut ctx).map_err(|source| RunError::Stage {
            role: self.stage.role(),
            source,
        })
    }

    /// [`Self::call`], then carries out what it queued.
    #[inline]
    fn step<R>(
        &mut self,
        now_ns: u64,
        f: impl FnOnce(&mut S, &mut Ctx) -> Result<R, StageError>,
    ) -> Result<R, RunError> {
        let r = self.call(now_ns, f)?;
        self.flush()?;
        Ok(r)
    }

    #[inline]
    fn flush(&mut self) -> Result<(), RunError> {
        for i in 0..self.outbox.len() {
            match self.outbox[i] {
                Action::Send(o, mut msg) => {
                    let Some(port) = self.output_port(o) else {
                        continue;
                    };
                    msg.stamp_sent(monotonic_ns());
                    self.transport.send(port, &msg)?;
                    if self.counted[o] {
                        self.report.sent += 1;
                    }
                }
                Action::Refresh(o) => {
                    if let Some(&(_, Some(port))) = self.outputs.get(o) {
                        self.transport.refresh(port)?;
                    }
                }
            }
        }
        self.outbox.clear();
        Ok(())
    }

    /// The port of output `o`, opening an optional one on its first use.
    fn output_port(&mut self, o: usize) -> Option<PortId> {
        let &(topic, port) = self.outputs.get(o)?;
        if port.is_some() || o < self.required || self.failed_optional.contains(&o) {
            return port;
        }
        match self.transport.publish(topic) {
            Ok(p) => {
                self.outputs[o].1 = Some(p);
                Some(p)
            }
            Err(e) => {
                eprintln!(
                    "warning: {}: running without its {} output: {e}",
                    self.stage.role(),
                    topic.suffix()
                );
                self.failed_optional.push(o);
                None
            }
        }
    }

    /// The input-driven loop.
    fn consume(&mut self, stop: &StopToken) -> Result<(), RunError> {
        loop {
            let stopping = stop.requested();
            let mut progress = false;
            for i in 0..self.inputs.len() {
                progress |= self.drain(i)?;
            }
            let now = monotonic_ns();
            for i in 0..self.inputs.len() {
                let input = &mut self.inputs[i];
                let (Some(d), Some(last)) = (input.spec.deadline_ns, input.last_arrival_ns) else {
                    continue;
                };
                if !input.expired && now > last.saturating_add(d) {
                    input.expired = true;
                    self.step(now, |s, ctx| s.on_deadline(i, ctx))?;
                    progress = true;
                }
            }
            progress |= self.process(now)?;
            if self.finished {
                return Ok(());
            }
            if progress {
                self.undrained = true;
                continue;
            }
            let all_closed = !self.inputs.is_empty() && self.inputs.iter().all(|i| i.closed);
            if stopping || all_closed {
                self.step(monotonic_ns(), |s, ctx| s.on_stop(ctx))?;
                return Ok(());
            }
            self.bad.poll(now);
            self.idle(now)?;
        }
    }

    /// The stage's round work, timed when it computes. Returns whether anything happened.
    #[inline]
    fn process(&mut self, now: u64) -> Result<bool, RunError> {
        let timed = self.compute.is_some();
        let t0 = if timed { monotonic_ns() } else { 0 };
        // Timed without the sends: they are the next hop's latency, not this stage's.
        let worked = self.call(now, |s, ctx| s.process(ctx))?;
        if worked && timed {
            let t1 = monotonic_ns();
            if let Some((_, lat)) = self.compute.as_mut() {
                lat.record(t1 - t0);
            }
        }
        let sent = self.outbox.iter().any(|a| matches!(a, Action::Send(..)));
        self.flush()?;
        Ok(worked || sent)
    }

    /// Takes everything waiting on input `i`. Returns whether anything arrived.
    #[inline]
    fn drain(&mut self, i: usize) -> Result<bool, RunError> {
        if self.inputs[i].closed {
            return Ok(false);
        }
        let mut any = false;
        loop {
            let msg = match self.transport.receive(self.inputs[i].port)? {
                Received::Msg(m) => m,
                Received::Empty => return Ok(any),
                Received::Closed => {
                    self.inputs[i].closed = true;
                    return Ok(true);
                }
            };
            any = true;
            self.accept(i, msg)?;
        }
    }

    #[inline]
    fn accept(&mut self, i: usize, msg: Msg) -> Result<(), RunError> {
        let now = monotonic_ns();
        if msg.topic() != self.inputs[i].spec.topic {
            // A transport that decodes by topic never does this; one that did is broken.
            return Err(TransportError::WrongType {
                topic: self.inputs[i].spec.topic.suffix().to_string(),
                expected: super::message::type_name(self.inputs[i].spec.topic),
                found: msg.type_name(),
            }
            .into());
        }
        if let Err(e) = msg.validate(now, &self.opts.limits) {
            self.bad.refuse(&mut self.report, &e, now);
            return Ok(());
        }
        if !self.step(now, |s, ctx| Ok(s.screen(i, &msg, ctx)))? {
            return Ok(());
        }
        let input = &mut self.inputs[i];
        if input.spec.sequenced {
            if let Some((seq, stamp)) = msg.seq_stamp() {
                let verdict = self.seq.observe_stamped(seq, stamp);
                if !self.bad.seq(verdict, msg.type_name(), seq, now) {
                    return Ok(());
                }
            }
        }
        for (spec, lat) in input.spec.latency.iter().zip(input.latency.iter_mut()) {
            let from = match spec.since {
                Since::Capture => msg.seq_stamp().map(|(_, s)| s),
                Since::Sent => msg.sent_ns(),
            };
            if let Some(from) = from {
                lat.record(now - from.min(now));
            }
        }
        if let (Some(w), Some((seq, stamp))) = (input.waiter.as_mut(), msg.seq_stamp()) {
            w.on_arrival(seq, stamp, now);
        }
        input.last_arrival_ns = Some(now);
        input.expired = false;
        self.step(now, |s, ctx| s.on_message(i, &msg, ctx))
    }

    /// Sleeps as the stage asks, never past an input's deadline.
    fn idle(&mut self, now: u64) -> Result<(), RunError> {
        let w = self.stage.wait_for(now);
        let mut until = w.until_ns;
        for input in &self.inputs {
            if let (Some(d), Some(last), false) =
                (input.spec.deadline_ns, input.last_arrival_ns, input.expired)
            {
                let due = last.saturating_add(d).saturating_add(1);
                until = Some(until.map_or(due, |u| u.min(due)));
            }
        }
        match w.input.and_then(|i| self.inputs.get_mut(i)) {
            Some(input) if !input.closed => {
                let port = input.port;
                match input.waiter.as_mut() {
                    Some(waiter) => {
                        let mut wake = PortWake {
                            transport: &mut *self.transport,
                            port,
                            wake_ports: &self.wake_ports,
                            undrained: &mut self.undrained,
                        };
                        waiter.idle(&mut wake, until)?;
                    }
                    None => {
                        let t = until.map_or(MAX_BLOCK_NS, |u| u.saturating_sub(now));
                        self.transport
                            .wait(port, Duration::from_nanos(t.min(MAX_BLOCK_NS)))?;
                    }
                }
            }
            _ => sleep_until_ns(until.unwrap_or(now + 1_000_000).min(now + MAX_BLOCK_NS)),
        }
        Ok(())
    }
}

impl<T: Transport, S: Source> Run<'_, T, S> {
    /// The periodic loop of a source; returns when its ticks started.
    fn source(&mut self, stop: &StopToken) -> Result<u64, RunError> {
        let period = self.stage.period_ns();
        if let Some(wait) = self.stage.await_readers() {
            self.await_readers(&wait.readers, wait.timeout_ns, stop)?;
        }
        tighten_timer_slack();
        let start = monotonic_ns();
        let mut n = 0u64;
        while !stop.requested() {
            sleep_until_ns(start + n * period);
            // A source's inputs are feedback (the robot state an operator in the loop looks
            // at): taken as they come, without waiting, just before the tick that uses them.
            for i in 0..self.inputs.len() {
                self.drain(i)?;
            }
            let more = self.step(monotonic_ns(), |s, ctx| s.tick(n, ctx))?;
            n += 1;
            if !more || self.finished {
                break;
            }
        }
        Ok(start)
    }

    /// Waits until each topic has its readers (refreshing every output meanwhile, so late
    /// joiners of a history topic get it), so nothing is published into the void.
    fn await_readers(
        &mut self,
        want: &[(Topic, usize)],
        timeout_ns: u64,
        stop: &StopToken,
    ) -> Result<(), RunError> {
        let until = monotonic_ns() + timeout_ns;
        loop {
            for &(_, port) in &self.outputs {
                if let Some(port) = port {
                    self.transport.refresh(port)?;
                }
            }
            let mut have = Vec::with_capacity(want.len());
            for &(topic, need) in want {
                let n = self.transport.readers(topic)?.unwrap_or(need);
                have.push((topic, n, need));
            }
            if have.iter().all(|&(_, n, need)| n >= need) {
                return Ok(());
            }
            let line = have
                .iter()
                .map(|(t, n, need)| format!("{} readers {n}/{need}", t.suffix()))
                .collect::<Vec<_>>()
                .join(", ");
            if stop.requested() {
                return Err(RunError::Stopped {
                    role: self.stage.role(),
                    what: "the other services".into(),
                });
            }
            if monotonic_ns() > until {
                return Err(RunError::NotReady {
                    role: self.stage.role(),
                    detail: format!(
                        "the other services did not connect within {:?} ({line})",
                        Duration::from_nanos(timeout_ns)
                    ),
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    }
}

impl<T: Transport, S: Stage> Run<'_, T, S> {
    fn finish(mut self, started: u64) -> Result<ServiceReport, RunError> {
        let now = monotonic_ns();
        self.bad.finish(&mut self.report, now);
        let role = self.stage.role();
        if self.inputs.iter().any(|i| i.spec.sequenced) {
            self.report.received = self.seq.received;
            self.report.missing = self.seq.missing;
            self.report.out_of_order = self.seq.out_of_order;
            self.report.last_seq = self.seq.last();
        }
        for input in &self.inputs {
            for (spec, lat) in input.spec.latency.iter().zip(&input.latency) {
                self.report.latency.insert(spec.name.into(), lat.summary());
            }
            if let (true, Some(w)) = (input.spec.report_wait, &input.waiter) {
                self.report.wait = w.stats();
            }
        }
        if let Some((name, lat)) = &self.compute {
            self.report.latency.insert((*name).into(), lat.summary());
        }
        self.stage
            .finish(&mut self.report)
            .map_err(|source| RunError::Stage { role, source })?;
        self.report.seconds = (monotonic_ns() - started) as f64 * 1e-9;
        Ok(self.report)
    }
}
