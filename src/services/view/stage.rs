//! The `view` stage: reads the pipeline's topics read-only (the pipeline does not notice
//! it, as with `monitor`) and, at a fixed frame rate rather than per message, publishes what
//! it last saw to the Foxglove channels. The pipeline never waits on it, and it never waits
//! on a client: see [`super::channels`] for how a slow client loses frames instead.

use std::net::SocketAddr;
use std::time::Instant;

use ipc_types::Topic;

use super::channels::Channels;
use super::painter::{ArmOptions, Painter, PainterOptions, Want};
use crate::runtime::report::ServiceReport;
use crate::runtime::{Ctx, InputSpec, Msg, OutputSpec, Stage, StageError, WaitFor};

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
    /// Where the arm's base stands, for the arm's links.
    pub arm: ArmOptions,
    /// The watched pipeline's configured obstacles, drawn until a set arrives on the topic.
    pub obstacles: Vec<([f64; 3], f64)>,
}

impl ViewOptions {
    /// What the painter needs of these.
    pub fn painter(&self) -> PainterOptions {
        PainterOptions {
            prefix: self.prefix.clone(),
            rate_hz: self.rate_hz,
            path_seconds: self.path_seconds,
            field: self.field.clone(),
            arm: self.arm,
            obstacles: self.obstacles.clone(),
        }
    }
}

const GOALS: usize = 0;
const POSES: usize = 1;
const INTENTS: usize = 2;
const COMMANDS: usize = 3;
const STATES: usize = 4;
const JOINTS: usize = 5;
const OBSTACLES: usize = 6;

/// The view.
pub struct ViewStage {
    opts: ViewOptions,
    channels: Option<Channels>,
    painter: Painter,
    started: Instant,
    max_clients: usize,
    limit_ns: Option<u64>,
    started_ns: u64,
}

/// CPU time (user + system) of this process so far, all threads, s.
fn process_cpu_seconds() -> f64 {
    // SAFETY: getrusage fills the struct we own.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    let tv = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    tv(u.ru_utime) + tv(u.ru_stime)
}

impl ViewStage {
    /// The stage serving on `channels` (opened beforehand, so a client can connect, and a
    /// taken address fails, before the pipeline is there).
    pub fn new(opts: ViewOptions, channels: Channels) -> Self {
        // Live frames are stamped when they are sent: the pipeline's clock at that moment,
        // on the epoch's time line (what Foxglove shows).
        let painter = Painter::new(opts.painter(), crate::runtime::clock::offset_ns());
        Self {
            channels: Some(channels),
            painter,
            started: Instant::now(),
            max_clients: 0,
            limit_ns: opts.duration_s.map(|d| (d * 1e9) as u64),
            started_ns: 0,
            opts,
        }
    }

    /// The address the server bound.
    pub fn addr(&self) -> Option<SocketAddr> {
        self.channels.as_ref().map(|c| c.addr)
    }

    /// Sends the log lines the painter wrote.
    fn flush_notes(&mut self) {
        let notes = self.painter.take_notes();
        if let Some(c) = &self.channels {
            for n in &notes {
                c.log.log(n);
            }
        }
    }

    fn frame(&mut self, now_ns: u64) {
        let Some(c) = &self.channels else { return };
        // With no subscriber nothing would be sent: build nothing either.
        let want = Want {
            scene: c.scene.has_sinks(),
            intent: c.intent.has_sinks(),
            field_again: c.take_field_request(),
            field: c.field.has_sinks(),
        };
        let f = self.painter.frame(now_ns, want);
        if let Some(field) = &f.field {
            c.field.log(field);
        }
        if let Some(json) = &f.intent {
            c.intent.log(json);
        }
        if let Some(scene) = &f.scene {
            c.scene.log(scene);
        }
    }

    fn stats(&mut self, now_ns: u64, refused: u64) {
        let Some(c) = &self.channels else { return };
        let clients = c.clients();
        self.max_clients = self.max_clients.max(clients);
        if let Some(json) = self.painter.stats(now_ns, refused, Some(clients)) {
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
            InputSpec::side(Topic::JointState),
            InputSpec::side(Topic::Obstacles),
        ]
    }

    fn outputs(&self) -> Vec<OutputSpec> {
        Vec::new()
    }

    fn start(&mut self, ctx: &mut Ctx) -> Result<(), StageError> {
        self.started = Instant::now();
        self.started_ns = ctx.now_ns;
        self.painter.start(ctx.now_ns);
        Ok(())
    }

    fn on_message(&mut self, input: usize, msg: &Msg, ctx: &mut Ctx) -> Result<(), StageError> {
        match (input, msg) {
            (GOALS, Msg::Goals(g)) => self.painter.on_goals(g, ctx.now_ns),
            (POSES, Msg::Pose(p)) => self.painter.on_pose(p),
            (INTENTS, Msg::Intent(i)) => self.painter.on_intent(i),
            (COMMANDS, Msg::Command(c)) => self.painter.on_command(c),
            (STATES, Msg::State(s)) => self.painter.on_state(s),
            (JOINTS, Msg::Joints(j)) => self.painter.on_joints(j),
            (OBSTACLES, Msg::Obstacles(o)) => self.painter.on_obstacles(o, ctx.now_ns),
            _ => {}
        }
        self.flush_notes();
        Ok(())
    }

    fn on_deadline(&mut self, input: usize, ctx: &mut Ctx) -> Result<(), StageError> {
        if input == COMMANDS {
            self.painter
                .on_safe_stop(ctx.now_ns, self.opts.command_timeout_ms);
            self.flush_notes();
        }
        Ok(())
    }

    fn process(&mut self, ctx: &mut Ctx) -> Result<bool, StageError> {
        // The runner's time of this round: the pipeline's clock.
        let now = crate::runtime::clock::monotonic_ns();
        self.painter.on_report(ctx.report, now);
        self.flush_notes();
        if self.painter.frame_due(now) {
            self.frame(now);
        }
        if self.painter.stats_due(now) {
            self.stats(now, ctx.report.invalid);
        }
        if self
            .limit_ns
            .is_some_and(|l| now.saturating_sub(self.started_ns) >= l)
        {
            ctx.finish();
        }
        Ok(false)
    }

    /// A timed sleep to the next frame, not a wait on any input: the view wakes at its
    /// frame rate whatever the pipeline's rate, and each round drains what arrived since
    /// (the subscribers' buffers hold `queue_depth` messages, far more than a frame's worth
    /// at 1 kHz; on overflow the oldest go, which only the view's own gap counts see).
    fn wait_for(&self, now_ns: u64) -> WaitFor {
        WaitFor {
            input: None,
            until_ns: Some(self.painter.next_frame_ns().max(now_ns)),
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
            self.painter.frames(),
            self.max_clients,
            100.0 * cpu / seconds.max(1e-9)
        );
        Ok(())
    }
}
