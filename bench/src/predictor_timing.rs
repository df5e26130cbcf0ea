//! Per-step timing of the predictors on synthetic but realistic input, shared by the
//! numpy-reference and scaling benchmarks: a hand path that approaches one goal under the
//! model with a sideways oscillation (so no goal fits exactly), goals on a ring, and the
//! thread CPU time of many steps per sample, so preemption on a shared machine does not
//! count.

use std::sync::Arc;

use glam::DVec3;
use shared_intent::behavior::Gmr;
use shared_intent::intent::{
    build_predictor, GoalPredictor, Method, Observation, Posterior, PredictorConfig, Window,
};

use crate::cpu::thread_cpu_seconds;
use crate::stats::median_p90;

/// Sample interval of the synthetic observations, s (the paper's 50 Hz).
pub const DT: f64 = 0.02;

/// `n` goals on a ring of radius `r` around the origin (z = 0.2 r for d = 3, else 0).
pub fn ring_goals(n: usize, r: f64, dim: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / n as f64;
            let z = if dim == 3 { 0.2 * r } else { 0.0 };
            DVec3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// A path of `len` observations from `start` heading for `goal` under `gmr`, bent by a slow
/// oscillation of amplitude `wobble` (model units/s); restarts from `start` whenever it
/// gets within 5 % of the start distance of the goal, so arbitrarily long inputs stay
/// informative.
pub fn hand_path(
    gmr: &Gmr,
    start: DVec3,
    goal: DVec3,
    wobble: f64,
    dim: usize,
    len: usize,
) -> Vec<Observation> {
    let mut x = start;
    let d0 = start.distance(goal);
    let mut out = Vec::with_capacity(len);
    for i in 0..len {
        let t = i as f64 * DT;
        let mut v = gmr.velocity_towards(x, goal)
            + DVec3::new(wobble * (3.0 * t).cos(), wobble * (2.0 * t).sin(), 0.0);
        if dim == 2 {
            v.z = 0.0;
        }
        out.push(Observation {
            seq: i as u64,
            time: t,
            position: x,
            velocity: v,
        });
        x += v * DT;
        if x.distance(goal) < 0.05 * d0 || !x.is_finite() {
            x = start;
        }
    }
    out
}

/// A predictor with the benchmark's settings: window `n`, rollout step [`DT`], `horizon`.
pub fn predictor(
    method: Method,
    gmr: Arc<Gmr>,
    n: usize,
    horizon: usize,
    goals: &[DVec3],
) -> Box<dyn GoalPredictor> {
    predictor_with(method, gmr, n, horizon, goals, |_| {})
}

/// [`predictor`] with its config changed by `tweak` first (e.g. SPD's `skip_below`).
pub fn predictor_with(
    method: Method,
    gmr: Arc<Gmr>,
    n: usize,
    horizon: usize,
    goals: &[DVec3],
    tweak: impl FnOnce(&mut PredictorConfig),
) -> Box<dyn GoalPredictor> {
    let mut cfg = PredictorConfig {
        window: n,
        ..Default::default()
    };
    cfg.spd.dt = Some(DT);
    cfg.spd.horizon = horizon;
    tweak(&mut cfg);
    let mut p = build_predictor(method, &cfg, gmr);
    p.set_goals(goals);
    p
}

/// How a timed step is taken.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepKind {
    /// What the pipeline does: one new observation enters the window, one step.
    Steady,
    /// The predictor's memory is reset before each step, so it recomputes everything for
    /// the full window (SPD: N rollouts per goal instead of one).
    Rebuild,
}

/// Median and p90 of the per-step thread CPU time, µs, over `samples` samples of `steps`
/// steps each, the window sliding along `path` (cycled).
pub fn time_steps(
    p: &mut dyn GoalPredictor,
    path: &[Observation],
    n: usize,
    kind: StepKind,
    samples: usize,
    steps: usize,
) -> (f64, f64) {
    let mut window = Window::new(n);
    let mut post = Posterior::default();
    let mut i = 0usize;
    let mut push = |w: &mut Window| {
        let mut o = path[i % path.len()];
        // Times must increase through the cycles.
        o.time = i as f64 * DT;
        o.seq = i as u64;
        w.push(o);
        i += 1;
    };
    for _ in 0..n {
        push(&mut window);
        p.step(&window, &mut post);
    }
    let mut per_step: Vec<f64> = (0..samples)
        .map(|_| {
            let t0 = thread_cpu_seconds();
            for _ in 0..steps {
                push(&mut window);
                if kind == StepKind::Rebuild {
                    p.reset();
                }
                p.step(&window, &mut post);
            }
            std::hint::black_box(&post);
            (thread_cpu_seconds() - t0) / steps as f64 * 1e6
        })
        .collect();
    median_p90(&mut per_step).unwrap_or((f64::NAN, f64::NAN))
}

/// The thread CPU time of each of `steps` single steady steps, into `lat` (ns): the
/// distribution a `--json` report's median and p99 come from (a per-step p99 needs every
/// step timed; the clock read costs well under 1 % of an SPD step).
pub fn time_each_step(
    p: &mut dyn GoalPredictor,
    path: &[Observation],
    n: usize,
    steps: usize,
    lat: &mut crate::stats::Lat,
) {
    let mut window = Window::new(n);
    let mut post = Posterior::default();
    for (i, o) in path.iter().cycle().take(n + steps).enumerate() {
        let mut o = *o;
        o.time = i as f64 * DT;
        o.seq = i as u64;
        window.push(o);
        let t0 = thread_cpu_seconds();
        p.step(&window, &mut post);
        let t1 = thread_cpu_seconds();
        if i >= n {
            lat.record(((t1 - t0) * 1e9).round() as u64);
        }
    }
    std::hint::black_box(&post);
}

/// Steps per sample so one sample takes about `target_s` of CPU, from a quick probe.
pub fn calibrate(
    p: &mut dyn GoalPredictor,
    path: &[Observation],
    n: usize,
    kind: StepKind,
    target_s: f64,
) -> usize {
    let (probe_us, _) = time_steps(p, path, n, kind, 1, 20);
    ((target_s * 1e6 / probe_us.max(0.01)) as usize).clamp(20, 2_000_000)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_intent::behavior::Gmr;

    #[test]
    fn path_and_timing_are_sane() {
        let gmr = Arc::new(Gmr::new(&crate::gmr_params::params(4, 3)).unwrap());
        let goals = ring_goals(4, 30.0, 3);
        assert_eq!(goals.len(), 4);
        assert!((goals[1].y - 30.0).abs() < 1e-9 && goals[1].x.abs() < 1e-9);
        let path = hand_path(&gmr, DVec3::new(40.0, -40.0, 5.0), goals[0], 2.0, 3, 200);
        assert_eq!(path.len(), 200);
        assert!(path.iter().all(|o| o.position.is_finite()));
        for m in [Method::Sdd, Method::Spd] {
            let mut p = predictor(m, gmr.clone(), 10, 5, &goals);
            let (med, p90) = time_steps(p.as_mut(), &path, 10, StepKind::Steady, 3, 10);
            assert!(med > 0.0 && p90 >= med, "{m:?}: {med} {p90}");
        }
    }
}
