//! The `view` stage: reads the pipeline's topics read-only (the pipeline does not notice
//! it, as with `monitor`) and, at a fixed frame rate rather than per message, publishes what
//! it last saw to the Foxglove channels. The pipeline never waits on it, and it never waits
//! on a client: see [`super::channels`] for how a slow client loses frames instead.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use foxglove::schemas::{log::Level, Log, Timestamp};
use hdrhistogram::Histogram;
use ipc_types::Topic;
use serde::Serialize;

use super::channels::Channels;
use super::frame::{Counts, ViewState};
use super::scene::{self, SceneInput};
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, Stage, StageError, WaitFor};

/// What `view` was asked for.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    pub prefix: String,
    /// Frames per second on `/scene` and `/intent`.
    pub rate_hz: f64,
    /// Seconds of hand and robot path drawn.
    pub path_seconds: f64,
    /// The actuator's command timeout: a longer silence of the command topic is counted as
    /// a safe stop (the actuator enters one then).
    pub command_timeout_ms: u64,
    /// Stop after this many seconds.
    pub duration_s: Option<f64>,
    /// The model infer runs and the speed limit its plan is bounded by, for `/field`
    /// (`None`: no field drawn).
    pub field: Option<(crate::behavior::Gmr, f64)>,
}

const GOALS: usize = 0;
const POSES: usize = 1;
const INTENTS: usize = 2;
const COMMANDS: usize = 3;
const STATES: usize = 4;

/// How often `/stats` is published.
const STATS_PERIOD: Duration = Duration::from_secs(1);

/// The `/stats` message.
#[derive(Debug, Serialize)]
struct Stats<'a> {
    elapsed_s: f64,
    #[serde(flatten)]
    counts: Counts,
    intent_rate_hz: f64,
    command_rate_hz: f64,
    refused: u64,
    clients: usize,
    frames: u64,
    latency_us: BTreeMap<&'static str, Percentiles>,
    prefix: &'a str,
}

#[derive(Debug, Serialize)]
struct Percentiles {
    p50: f64,
    p99: f64,
    samples: u64,
}

/// One latency over the last stats period, from the messages' own stamps.
struct Window {
    name: &'static str,
    hist: Histogram<u64>,
}

impl Window {
    fn new(name: &'static str) -> Self {
        // Constant bounds within hdrhistogram's limits: creation cannot fail.
        let hist = Histogram::new_with_bounds(1, 60_000_000_000, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        Self { name, hist }
    }

    fn record(&mut self, earlier_ns: u64, later_ns: u64) {
        if later_ns >= earlier_ns {
            self.hist
                .saturating_record((later_ns - earlier_ns).clamp(1, 60_000_000_000));
        }
    }

    fn take(&mut self) -> Percentiles {
        let us = |q: f64| self.hist.value_at_quantile(q) as f64 / 1000.0;
        let p = Percentiles {
            p50: us(0.5),
            p99: us(0.99),
            samples: self.hist.len(),
        };
        self.hist.reset();
        p
    }
}

/// The view.
pub struct ViewStage {
    opts: ViewOptions,
    channels: Option<Channels>,
    state: ViewState,
    /// Goal ids on the scene now, to delete those a new goal set no longer has.
    drawn_goals: Vec<u32>,
    /// The goals the field was last drawn for.
    field_goals: Vec<(u32, [f64; 3])>,
    windows: [Window; 2],
    refused_seen: u64,
    issues_seen: BTreeMap<String, u64>,
    period: Duration,
    started: Instant,
    next_frame: Instant,
    next_stats: Instant,
    at_stats: (u64, u64, Instant),
    frames: u64,
    max_clients: usize,
    limit: Option<Duration>,
}

/// CPU time (user + system) of this process so far, all threads, s.
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct we own.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl ViewStage {
    /// The stage serving on `channels` (opened beforehand, so a client can connect, and a
    /// taken address fails, before the pipeline is there).
    pub fn new(opts: ViewOptions, channels: Channels) -> Self {
        let now = Instant::now();
        let period = Duration::from_secs_f64(1.0 / opts.rate_hz);
        let path_cap = (opts.path_seconds * opts.rate_hz).ceil().max(2.0) as usize;
        Self {
            channels: Some(channels),
            state: ViewState::new(path_cap),
            drawn_goals: Vec::new(),
            field_goals: Vec::new(),
            windows: [
                Window::new("pose_to_intent_sent"),
                Window::new("pose_to_command_sent"),
            ],
            refused_seen: 0,
            issues_seen: BTreeMap::new(),
            period,
            started: now,
            next_frame: now,
            next_stats: now + STATS_PERIOD,
            at_stats: (0, 0, now),
            frames: 0,
            max_clients: 0,
            limit: opts.duration_s.map(Duration::from_secs_f64),
            opts,
        }
    }

    /// The address the server bound.
    pub fn addr(&self) -> Option<SocketAddr> {
        self.channels.as_ref().map(|c| c.addr)
    }

    fn log(&self, level: Level, message: String) {
        if let Some(c) = &self.channels {
            let ns = wall_ns();
            c.log.log(&Log {
                timestamp: Some(Timestamp::new(
                    (ns / 1_000_000_000) as u32,
                    (ns % 1_000_000_000) as u32,
                )),
                level: level as i32,
                message,
                name: format!("{}/view", self.opts.prefix),
                file: String::new(),
                line: 0,
            });
        }
    }

    /// A log line per kind of input the view's validation refused since the last round
    /// (the counts come from the runner, which refuses before the stage sees a message).
    fn log_refusals(&mut self, report: &ServiceReport) {
        if report.invalid == self.refused_seen {
            return;
        }
        let new = report.invalid - self.refused_seen;
        self.refused_seen = report.invalid;
        let kinds: Vec<String> = report
            .issues
            .iter()
            .filter_map(|(k, &n)| {
                let before = self.issues_seen.get(k).copied().unwrap_or(0);
                (n > before).then(|| format!("{k} ×{}", n - before))
            })
            .collect();
        self.issues_seen = report.issues.clone();
        self.log(
            Level::Warning,
            format!(
                "refused {new} input message(s) on {} ({}); first refused: {}",
                self.opts.prefix,
                kinds.join(", "),
                report.first_invalid.as_deref().unwrap_or("?")
            ),
        );
    }

    fn on_goals(&mut self, g: &ipc_types::GoalSet) {
        if self.state.on_goals(g) {
            let n = self.state.goals.len();
            self.log(
                Level::Info,
                format!("goal set version {} with {n} goals", g.version),
            );
        }
    }

    /// A command; a log line when it changes between stale and fresh intents.
    fn on_command(&mut self, c: &ipc_types::Command) {
        self.windows[1].record(c.stamp_ns, c.sent_ns);
        if !self.state.on_command(c) {
            return;
        }
        if c.flags & ipc_types::command_flags::INTENT_STALE != 0 {
            self.log(
                Level::Warning,
                format!(
                    "seq {}: no fresh intent, blend passes the user through (α = 0)",
                    c.seq
                ),
            );
        } else {
            self.log(Level::Info, format!("seq {}: intents fresh again", c.seq));
        }
    }

    fn frame(&mut self) {
        self.state.sample_paths();
        let Some(c) = &self.channels else { return };
        let time_ns = wall_ns();
        // The field: to a client that just subscribed, and again when the goal set changed.
        let wanted = c.take_field_request() || self.field_goals != self.state.goals;
        if let Some((gmr, limit)) = self.opts.field.as_ref().filter(|_| wanted) {
            if c.field.has_sinks() && !self.state.goals.is_empty() {
                c.field.log(&super::field::build(
                    gmr,
                    *limit,
                    &self.state.goals,
                    time_ns,
                ));
            }
            self.field_goals.clone_from(&self.state.goals);
        }
        self.frames += 1;
        // With no subscriber nothing would be sent: build nothing either.
        if c.intent.has_sinks() {
            if let Some(f) = self.state.intent_frame() {
                // Serialising plain numbers cannot fail; a failure would lose one frame only.
                if let Ok(json) = serde_json::to_vec(&f) {
                    c.intent.log(&json);
                }
            }
        }
        if !c.scene.has_sinks() {
            return;
        }
        let goals = self.state.goal_views();
        let ids: Vec<u32> = goals.iter().map(|g| g.id).collect();
        if ids != self.drawn_goals {
            let gone = self
                .drawn_goals
                .iter()
                .filter(|id| !ids.contains(id))
                .map(|id| format!("goal/{id}"));
            c.scene.log(&scene::deletions_for(gone, time_ns));
            self.drawn_goals = ids;
        }
        let hand_path: Vec<[f64; 3]> = self.state.hand_path.iter().copied().collect();
        let robot_path: Vec<[f64; 3]> = self.state.robot_path.iter().copied().collect();
        let update = scene::build(&SceneInput {
            time_ns,
            goals: &goals,
            hand: self.state.hand,
            hand_path: &hand_path,
            robot: self.state.robot,
            robot_path: &robot_path,
            arrows: self.state.arrows(),
            intent_seq: self.state.intent.map(|i| i.seq),
        });
        c.scene.log(&update);
    }

    fn stats(&mut self, now: Instant, refused: u64) {
        let (intents, commands, at) = self.at_stats;
        let dt = (now - at).as_secs_f64().max(1e-9);
        let counts = self.state.counts;
        self.at_stats = (counts.intents, counts.commands, now);
        let latency_us = self
            .windows
            .iter_mut()
            .map(|w| (w.name, w.take()))
            .collect();
        let Some(c) = &self.channels else { return };
        let clients = c.clients();
        self.max_clients = self.max_clients.max(clients);
        let stats = Stats {
            elapsed_s: (now - self.started).as_secs_f64(),
            counts,
            intent_rate_hz: (counts.intents - intents) as f64 / dt,
            command_rate_hz: (counts.commands - commands) as f64 / dt,
            refused,
            clients,
            frames: self.frames,
            latency_us,
            prefix: &self.opts.prefix,
        };
        if let Ok(json) = serde_json::to_vec(&stats) {
            c.stats.log(&json);
        }
    }
}

impl Stage for ViewStage {
    fn role(&self) -> &'static str {
        "view"
    }

    fn inputs(&self) -> Vec<InputSpec> {
        vec![
            InputSpec::side(Topic::Goals),
            InputSpec::side(Topic::HandPose),
            InputSpec::side(Topic::Intent),
            InputSpec::side(Topic::Command).with_deadline(self.opts.command_timeout_ms * 1_000_000),
            InputSpec::side(Topic::RobotState),
        ]
    }

    fn outputs(&self) -> Vec<Topic> {
        Vec::new()
    }

    fn start(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        self.started = Instant::now();
        self.next_frame = self.started;
        self.next_stats = self.started + STATS_PERIOD;
        self.at_stats = (0, 0, self.started);
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, _ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(g)) => self.on_goals(g),
            (POSES, Msg::Pose(p)) => self.state.hand = Some(p.position),
            (INTENTS, Msg::Intent(i)) => {
                self.windows[0].record(i.stamp_ns, i.sent_ns);
                self.state.on_intent(i);
            }
            (COMMANDS, Msg::Command(c)) => self.on_command(c),
            (STATES, Msg::State(s)) => self.state.robot = Some(s.position),
            _ => {}
        }
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, _ctx: &mut Ctx) -> Result<(), StageError> {
        if input == COMMANDS {
            self.state.counts.safe_stops += 1;
            self.log(
                Level::Warning,
                format!(
                    "no command for {} ms: the actuator holds the arm (safe stop)",
                    self.opts.command_timeout_ms
                ),
            );
        }
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        let now = Instant::now();
        self.log_refusals(ctx.report);
        if now >= self.next_frame {
            self.frame();
            // On schedule, not drifting: a late frame does not push the later ones back,
            // and a long stall does not cause a burst.
            self.next_frame += self.period;
            if self.next_frame < now {
                self.next_frame = now + self.period;
            }
        }
        if now >= self.next_stats {
            self.stats(now, ctx.report.invalid);
            self.next_stats = now + STATS_PERIOD;
        }
        if self.limit.is_some_and(|l| now - self.started >= l) {
            ctx.finish();
        }
        Ok(false)
    }

    /// A timed sleep to the next frame, not a wait on any input: the view wakes at its
    /// frame rate whatever the pipeline's rate, and each round drains what arrived since
    /// (the subscribers' buffers hold `queue_depth` messages, far more than a frame's worth
    /// at 1 kHz; on overflow the oldest go, which only the view's own gap counts see).
    fn wait_for(&self, now_ns: u64) -> WaitFor {
        let to_frame = self.next_frame.saturating_duration_since(Instant::now());
        WaitFor {
            input: None,
            until_ns: Some(now_ns + to_frame.as_nanos() as u64),
        }
    }

    fn on_stop(&mut self, _ctx: &mut Ctx) -> Result<(), StageError> {
        if let Some(c) = self.channels.as_mut() {
            c.shutdown();
        }
        Ok(())
    }

    /// One line on stderr: what was sent and what it cost (the whole process: the SDK's
    /// server threads included), so a user and the benchmark see the view's own CPU.
    fn finish(&mut self, _report: &mut ServiceReport) -> Result<(), StageError> {
        let seconds = self.started.elapsed().as_secs_f64();
        let cpu = process_cpu_seconds();
        eprintln!(
            "view: {} frames in {seconds:.1} s, at most {} client(s) at once, CPU {cpu:.2} s ({:.1} % of one core)",
            self.frames,
            self.max_clients,
            100.0 * cpu / seconds.max(1e-9)
        );
        Ok(())
    }
}
