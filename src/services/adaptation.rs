//! Online adaptation in the `infer` service (`[infer] adapt = true`): the observations infer
//! makes go to a background thread that cuts them into approaches, refits the behaviour
//! model with the stable learner and checks each candidate
//! ([`crate::behavior::adapt`]); an accepted model comes back with its predictor built, and
//! infer swaps it in between two steps ([`super::infer_step::InferStep::replace_model`]).
//!
//! Why a thread, a bounded channel and a one-model slot: a refit takes 0.1–0.3 s, a step
//! tens of microseconds. Infer hands each observation over with `try_send` on a bounded
//! channel (no allocation, no lock: the receiving thread never blocks on it but polls, so a
//! send never has a sleeper to wake), and counts what a full channel drops rather than
//! waiting. A finished model goes into a slot that holds one: a newer model replaces one
//! infer has not taken yet (the newest wins), and infer takes it with `try_lock`, which never
//! waits on the worker. Everything the refit allocates is allocated on the worker's thread;
//! the swap itself moves a box.
//!
//! While a refit runs the worker raises a flag, and infer records its step's latency into a
//! histogram of its own as well: the report's `inference_during_refits` is the inference
//! budget's test under the load a refit puts on the machine, not diluted by the seconds
//! between refits.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::config::{Budget, InferConfig};
use super::predictor::BuiltPredictor;
use crate::behavior::adapt::{AdaptError, AdaptOptions, Adapter, ApproachCutter};
use crate::behavior::{ComponentChoice, Gmr};
use crate::runtime::latency::{LatencySummary, StageLatency};

/// What online adaptation did in an `infer` run (in infer's report, its
/// [`super::infer::InferFigures`]).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AdaptationReport {
    /// Version of the model in force at the end (0: the starting model).
    pub model_version: u32,
    /// Approaches learned from.
    pub approaches: u32,
    pub refits: u64,
    /// Refits whose model failed the acceptance check (not swapped in), and the first reason.
    pub refused: u64,
    pub first_refusal: Option<String>,
    pub refit_median_s: f64,
    pub refit_max_s: f64,
    /// Observations a full queue dropped (the worker fell more than 8 s behind).
    pub dropped_observations: u64,
    /// Infer's step latency over the steps that overlapped a refit, against the inference
    /// budget (the whole run's is the `inference` stage's).
    #[serde(default)]
    pub inference_during_refits: Option<LatencySummary>,
}

/// `[infer.adaptation]`: how online adaptation keeps approaches and refits (the defaults
/// are [`AdaptOptions::default`]'s, fixed before any result).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptationConfig {
    /// Approaches kept (the newest); older ones are forgotten.
    pub buffer: usize,
    /// Until this many approaches, rollouts of the starting model fill the training set.
    pub prior: usize,
    /// An approach ends where the user's command rests within this distance of a goal, m,
    pub goal_radius: f64,
    /// for this long, s.
    pub dwell_s: f64,
    /// Largest K the refit's BIC search tries.
    pub max_components: usize,
    /// Write every accepted model here as `model-v<N>.json` (a directory; created).
    pub save_dir: Option<PathBuf>,
}

impl Default for AdaptationConfig {
    fn default() -> Self {
        let d = AdaptOptions::default();
        Self {
            buffer: d.buffer,
            prior: d.prior,
            goal_radius: d.goal_radius,
            dwell_s: d.dwell_s,
            max_components: match d.learn.components {
                ComponentChoice::Auto { max } => max,
                ComponentChoice::Fixed(k) => k,
            },
            save_dir: None,
        }
    }
}

impl AdaptationConfig {
    /// The core's options, checked.
    pub fn options(&self) -> Result<AdaptOptions, AdaptError> {
        let mut o = AdaptOptions {
            buffer: self.buffer,
            prior: self.prior,
            goal_radius: self.goal_radius,
            dwell_s: self.dwell_s,
            ..AdaptOptions::default()
        };
        o.learn.components = ComponentChoice::Auto {
            max: self.max_components,
        };
        o.check()?;
        Ok(o)
    }
}

/// Observations queued for the worker: 8 s at 1 kHz, more than a refit takes.
const QUEUE: usize = 8192;

/// What infer hands the worker.
enum Feed {
    Observation { t: f64, p: DVec3, v: DVec3 },
    Goals(Arc<[DVec3]>),
}

/// An accepted model, ready to swap in.
pub struct Swap {
    pub built: BuiltPredictor,
    pub gmr: Arc<Gmr>,
    pub version: u32,
    pub approaches: u32,
}

/// The newest accepted model infer has not taken yet.
type Slot = Arc<Mutex<Option<Swap>>>;

/// Infer's end of the worker.
pub struct AdaptationWorker {
    feed: SyncSender<Feed>,
    latest: Slot,
    /// Raised by the worker while it refits and builds a model.
    refitting: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    shared: Arc<Mutex<AdaptationReport>>,
    dropped: u64,
    /// Inference steps that ran while a refit did (allocated here, recorded without).
    during_refits: StageLatency,
}

impl AdaptationWorker {
    /// Starts the worker adapting `prior` (the model infer starts with) for `infer`'s
    /// predictor.
    /// `budget`: the inference budget, which the steps during refits are held to.
    pub fn start(infer: &InferConfig, prior: Arc<Gmr>, budget: Budget) -> anyhow::Result<Self> {
        let opts = infer
            .adaptation
            .options()
            .map_err(|e| anyhow::anyhow!("infer.adaptation: {e}"))?;
        if let Some(dir) = &infer.adaptation.save_dir {
            std::fs::create_dir_all(dir)
                .map_err(|e| anyhow::anyhow!("infer.adaptation.save_dir {}: {e}", dir.display()))?;
        }
        // Check that the predictor builds before the thread relies on it.
        super::predictor::build(infer, prior.clone())?;
        let adapter = Adapter::new(prior, opts.clone())
            .map_err(|e| anyhow::anyhow!("infer.adaptation: {e}"))?;
        let (feed, inbox) = mpsc::sync_channel(QUEUE);
        let latest: Slot = Arc::new(Mutex::new(None));
        let refitting = Arc::new(AtomicBool::new(false));
        let stop = Arc::new(AtomicBool::new(false));
        let shared = Arc::new(Mutex::new(AdaptationReport::default()));
        let worker = Worker {
            cutter: ApproachCutter::new(&opts),
            adapter,
            goals: Arc::from(Vec::new()),
            infer: infer.clone(),
            inbox,
            latest: latest.clone(),
            refitting: refitting.clone(),
            stop: stop.clone(),
            shared: shared.clone(),
            refit_s: Vec::new(),
        };
        let thread = std::thread::Builder::new()
            .name("infer-adapt".into())
            .spawn(move || worker.run())
            .map_err(|e| anyhow::anyhow!("starting the adaptation thread: {e}"))?;
        Ok(Self {
            feed,
            latest,
            refitting,
            stop,
            thread: Some(thread),
            shared,
            dropped: 0,
            during_refits: StageLatency::new(budget),
        })
    }

    /// Hands over one observation (hot path: never blocks, never allocates).
    pub fn observe(&mut self, t: f64, p: DVec3, v: DVec3) {
        match self.feed.try_send(Feed::Observation { t, p, v }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }

    /// A new goal set (rare: allocates the copy the worker keeps).
    pub fn set_goals(&mut self, goals: &[[f64; 3]]) {
        let g: Arc<[DVec3]> = goals.iter().map(|&p| DVec3::from_array(p)).collect();
        if self.feed.try_send(Feed::Goals(g)).is_err() {
            self.dropped += 1;
        }
    }

    /// The newest model accepted since the last call, if any. Never waits: while the
    /// worker holds the slot (for the moment it takes to move a model in), the model is
    /// taken at the next step.
    pub fn take_model(&mut self) -> Option<Swap> {
        self.latest.try_lock().ok().and_then(|mut slot| slot.take())
    }

    /// Whether a refit is running now.
    pub fn refitting(&self) -> bool {
        self.refitting.load(Ordering::Relaxed)
    }

    /// Records an inference step that overlapped a refit (hot path: never allocates).
    pub fn record_during_refit(&mut self, ns: u64) {
        self.during_refits.record(ns);
    }

    /// Stops the worker (after a refit in progress) and returns what it did.
    pub fn finish(&mut self) -> AdaptationReport {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            if t.join().is_err() {
                eprintln!("infer: the adaptation thread panicked");
            }
        }
        let mut r = self.shared.lock().map(|r| r.clone()).unwrap_or_default();
        r.dropped_observations = self.dropped;
        r.inference_during_refits = Some(self.during_refits.summary());
        r
    }
}

impl Drop for AdaptationWorker {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// The worker thread's state.
struct Worker {
    cutter: ApproachCutter,
    adapter: Adapter,
    goals: Arc<[DVec3]>,
    infer: InferConfig,
    inbox: Receiver<Feed>,
    latest: Slot,
    refitting: Arc<AtomicBool>,
    stop: Arc<AtomicBool>,
    shared: Arc<Mutex<AdaptationReport>>,
    refit_s: Vec<f64>,
}

impl Worker {
    fn run(mut self) {
        let mut version = 0u32;
        while !self.stop.load(Ordering::Relaxed) {
            let mut fresh = false;
            loop {
                match self.inbox.try_recv() {
                    Ok(Feed::Goals(g)) => self.goals = g,
                    Ok(Feed::Observation { t, p, v }) => {
                        if let Some(a) = self.cutter.push(t, p, v, &self.goals) {
                            self.adapter.add(a);
                            fresh = true;
                        }
                    }
                    Err(TryRecvError::Empty) => break,
                    Err(TryRecvError::Disconnected) => return,
                }
            }
            if !fresh {
                // Polled, not blocked on: a blocked receiver would make every send wake it.
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
            self.refitting.store(true, Ordering::Relaxed);
            let started = Instant::now();
            let outcome = self.adapter.refit();
            self.refit_s.push(started.elapsed().as_secs_f64());
            let approaches = self.adapter.seen() as u32;
            match outcome {
                None => {}
                Some(Ok(model)) => {
                    version += 1;
                    if let Some(dir) = &self.infer.adaptation.save_dir {
                        let path = dir.join(format!("model-v{version}.json"));
                        if let Err(e) = model.save(&path) {
                            eprintln!("infer: adaptation: saving {}: {e}", path.display());
                        }
                    }
                    let gmr = Arc::new(model.gmr().clone());
                    match super::predictor::build(&self.infer, gmr.clone()) {
                        Ok(built) => {
                            eprintln!(
                                "infer: adaptation: model v{version} from {approaches} approaches \
                                 ({} components) swapped in",
                                gmr.components()
                            );
                            let swap = Swap {
                                built,
                                gmr,
                                version,
                                approaches,
                            };
                            // A model infer has not taken yet is superseded by this one.
                            match self.latest.lock() {
                                Ok(mut slot) => *slot = Some(swap),
                                Err(_) => {
                                    eprintln!("infer: adaptation: the model slot is poisoned")
                                }
                            }
                        }
                        Err(e) => eprintln!("infer: adaptation: building the predictor: {e:#}"),
                    }
                }
                Some(Err(e)) => {
                    eprintln!("infer: adaptation: refit after {approaches} approaches {e}");
                    if let Ok(mut r) = self.shared.lock() {
                        r.refused += 1;
                        r.first_refusal.get_or_insert_with(|| e.to_string());
                    }
                }
            }
            self.refitting.store(false, Ordering::Relaxed);
            self.publish(version, approaches);
        }
    }

    fn publish(&mut self, version: u32, approaches: u32) {
        let mut sorted = self.refit_s.clone();
        sorted.sort_by(f64::total_cmp);
        if let Ok(mut r) = self.shared.lock() {
            r.model_version = version;
            r.approaches = approaches;
            r.refits = sorted.len() as u64;
            r.refit_median_s = sorted.get(sorted.len() / 2).copied().unwrap_or(0.0);
            r.refit_max_s = sorted.last().copied().unwrap_or(0.0);
        }
    }
}
