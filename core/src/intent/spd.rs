//! SPD, short-term path distance (paper eq. 7): C_G = DTW(ζ_{U_{T−(N−1)}→U_T} ⊕ ξ*_{U_T→G},
//! ζ*_{U_{T−(N−1)}→G}), the distance between the observed window continued by the model's
//! path from U_T and the path the model would have taken from the window's first point.
//!
//! Rollouts dominate the cost, so each is computed once: when an observation enters the
//! window its rollout to every goal (N + horizon points) is stored in a per-goal ring slot.
//! That same rollout serves twice: now as ξ*_{U_T→G}, and N − 1 steps later, when the
//! observation has become the window's first, as the reference ζ*_{U_{T−(N−1)}→G}. A step
//! therefore rolls out once per goal and runs one DTW per goal; nothing is allocated.

use std::sync::Arc;

use glam::DVec3;

use super::config::{PredictorConfig, SpdConfig};
use super::goal_slots::GoalSlots;
use super::mirror::Mirror;
use super::posterior::max_entropy;
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};
use crate::assist::Obstacles;
use crate::behavior::lanes::{blocks_for, Lanes8, PointBlock};
use crate::behavior::simd::Vector;
use crate::behavior::simd::{isa, Fma, Fused, Isa, Portable};
use crate::behavior::{
    dtw_distance_lanes, dtw_lower_bounds_lanes, DtwLanesScratch, Gmr, Lanes, LANES,
};

/// Rollout step used before two observations give a sample interval (50 Hz, the paper's rate).
const FALLBACK_DT: f64 = 0.02;

pub struct Spd {
    gmr: Arc<Gmr>,
    cfg: SpdConfig,
    epsilon: f64,
    slots: GoalSlots,
    mirror: Mirror,
    /// Points per stored rollout: N + horizon.
    len: usize,
    /// [`Lanes`] blocks that hold one point per goal.
    blocks: usize,
    /// rollouts[(slot * len + j) * blocks + b]: point j of the rollouts from that slot's
    /// position, goal `b * LANES + lane` in each lane (point-major, as the DTW reads them).
    rollouts: Vec<Lanes>,
    /// lengths[slot * MAX_GOALS + g]: points actually used of a rollout (fewer than `len`
    /// when it converged early; the lane still holds `len` integrated points).
    lengths: Vec<usize>,
    /// The goals in lanes, padded by repeating the last goal.
    goal_lanes: Vec<Lanes>,
    /// ζ_{U_{T−(N−1)}→U_T} ⊕ ξ*_{U_T→G} per goal, point-major like `rollouts`.
    joined: Vec<Lanes>,
    dtw: DtwLanesScratch,
    skip: SkipScratch,
    /// The rollouts follow the field modulated round these ([`GoalPredictor::set_obstacles`]).
    obstacles: Obstacles,
}

impl Spd {
    pub fn new(cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        let mirror = Mirror::new(cfg.window);
        let len = mirror.capacity() + cfg.spd.horizon.max(1);
        Self {
            gmr,
            cfg: cfg.spd,
            epsilon: cfg.epsilon,
            slots: GoalSlots::new(cfg.priors.clone()),
            mirror,
            len,
            blocks: 0,
            rollouts: Vec::new(),
            lengths: Vec::new(),
            goal_lanes: Vec::new(),
            joined: Vec::new(),
            dtw: DtwLanesScratch::with_capacity(MAX_GOALS, len),
            skip: SkipScratch::with_capacity(len),
            obstacles: Obstacles::none(),
        }
    }

    fn dt(&self, window: &Window) -> f64 {
        if let Some(dt) = self.cfg.dt {
            return dt;
        }
        match (window.first(), window.latest()) {
            (Some(a), Some(b)) if window.len() >= 2 => {
                let dt = (b.time - a.time) / (window.len() - 1) as f64;
                if dt.is_finite() && dt > 0.0 {
                    dt
                } else {
                    FALLBACK_DT
                }
            }
            _ => FALLBACK_DT,
        }
    }

    /// Rolls out from view index `i`'s position to every goal, in the best build the
    /// processor has (the rollouts are most of a step, see [`crate::behavior::simd`]).
    fn compute_slot(&mut self, i: usize, dt: f64) {
        match isa() {
            // SAFETY: the processor has AVX-512 F and VL, AVX2 and FMA (`isa` checked).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { self.compute_slot_avx512(i, dt) },
            // SAFETY: the processor has AVX2 and FMA (`isa` checked).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2Fma => unsafe { self.compute_slot_avx2(i, dt) },
            _ => self.compute_slot_in::<Portable, false>(i, dt),
        }
    }

    /// [`Spd::compute_slot_in`] compiled for AVX2 and FMA.
    ///
    /// # Safety
    ///
    /// The processor must support AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn compute_slot_avx2(&mut self, i: usize, dt: f64) {
        self.compute_slot_in::<Fused, false>(i, dt)
    }

    /// [`Spd::compute_slot_in`] compiled for AVX-512 ([`Isa::Avx512`]: the AVX2+FMA
    /// arithmetic with twice the registers).
    ///
    /// # Safety
    ///
    /// The processor must support AVX-512 F and VL, AVX2 and FMA.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx2,fma")]
    unsafe fn compute_slot_avx512(&mut self, i: usize, dt: f64) {
        self.compute_slot_in::<Fused, true>(i, dt)
    }

    /// The rollouts of slot `i` in build `F`; `WIDE` (the AVX-512 build) integrates eight
    /// goals per vector ([`Lanes8`]) where at least two blocks remain, else four
    /// ([`Lanes`]), two blocks in flight where there are two.
    #[inline(always)]
    fn compute_slot_in<F: Fma, const WIDE: bool>(&mut self, i: usize, dt: f64) {
        let start = self.mirror.get(i).position;
        let slot = self.mirror.slot(i);
        let (len, blocks) = (self.len, self.blocks);
        let paths = &mut self.rollouts[slot * len * blocks..(slot + 1) * len * blocks];
        let mut b = 0;
        while b < blocks {
            let mut lengths = [len; 2 * Lanes8::POINTS];
            let rest = blocks - b;
            let goals = &self.goal_lanes[b..];
            // No closure here: a closure does not inherit its caller's target features, so
            // inside the AVX builds it would compile its `mul_add`s as library calls.
            let run = Rollout {
                gmr: &self.gmr,
                obstacles: &self.obstacles,
                start,
                dt,
                tolerance: self.cfg.tolerance,
                blocks,
                first: b,
            };
            let step = if WIDE && rest >= 4 {
                let wide = [Lanes8::load(goals), Lanes8::load(&goals[2..])];
                run.blocks::<F, Lanes8, 2>(&wide, paths, &mut lengths);
                4
            } else if WIDE && rest >= 2 {
                run.blocks::<F, Lanes8, 1>(&[Lanes8::load(goals)], paths, &mut lengths);
                2
            } else if rest >= 2 {
                run.blocks::<F, Lanes, 2>(&[goals[0], goals[1]], paths, &mut lengths);
                2
            } else {
                run.blocks::<F, Lanes, 1>(&[goals[0]], paths, &mut lengths);
                1
            };
            let first = b * LANES;
            let n = (step * LANES).min(self.slots.count.saturating_sub(first));
            let row = &mut self.lengths[slot * MAX_GOALS + first..][..n];
            row.copy_from_slice(&lengths[..n]);
            b += step;
        }
    }
}

/// What the rollouts of one slot share: the field, the start, and where the goals' blocks
/// go in the point-major paths.
struct Rollout<'a> {
    gmr: &'a Gmr,
    obstacles: &'a Obstacles,
    start: DVec3,
    dt: f64,
    tolerance: f64,
    /// [`Lanes`] blocks per point of a path.
    blocks: usize,
    /// The first of the blocks these rollouts write.
    first: usize,
}

impl Rollout<'_> {
    /// Forward Euler of ξ̇ = f̂(ξ − G) (modulated round the obstacles where there are any)
    /// from the start towards the goals of `B` point blocks (`goals`), one point per lane
    /// into point-major `paths`. Per lane as the one-goal rollout: the path stops counting
    /// (`lengths`, one entry per goal, initially the full length) after the first point
    /// within `tolerance` of its goal, and a non-finite state repeats the last finite point,
    /// so the path stays usable. Lanes keep integrating after they stop, so every point
    /// written is a real state of the rollout (the DTW reads past a short lane's end and
    /// ignores it). Every lane is the same arithmetic in every block width.
    #[inline(always)]
    fn blocks<F: Fma, P: PointBlock, const B: usize>(
        &self,
        goals: &[P; B],
        paths: &mut [Lanes],
        lengths: &mut [usize],
    ) {
        let mut x = [P::splat(self.start); B];
        let tol2 = self.tolerance * self.tolerance;
        let mut stopped = [false; 2 * Lanes8::POINTS];
        let goals_xyz = goals.map(|g| g.xyz());
        let dt = P::V::splat(self.dt);
        let per = P::POINTS / LANES;
        for (i, point) in paths.chunks_exact_mut(self.blocks).enumerate() {
            for (b, xb) in x.iter().enumerate() {
                xb.store(&mut point[self.first + b * per..]);
            }
            let diff: [[P::V; 3]; B] = std::array::from_fn(|b| {
                let (xb, g) = (x[b].xyz(), goals_xyz[b]);
                [xb[0] - g[0], xb[1] - g[1], xb[2] - g[2]]
            });
            if tol2 > 0.0 {
                for (b, d) in diff.iter().enumerate() {
                    let d = P::from_xyz(*d);
                    for l in 0..P::POINTS {
                        let k = b * P::POINTS + l;
                        if !stopped[k] && d.get(l).length_squared() <= tol2 {
                            stopped[k] = true;
                            lengths[k] = i + 1;
                        }
                    }
                }
                if stopped[..B * P::POINTS].iter().all(|&s| s) {
                    return;
                }
            }
            let mut v = self.gmr.velocity_xyz_in::<F, P::V, B>(&diff);
            if !self.obstacles.is_empty() {
                // Round the obstacles, lane by lane (only where a scene has any).
                for (vb, xb) in v.iter_mut().zip(&x) {
                    let mut block = P::from_xyz(*vb);
                    for l in 0..P::POINTS {
                        block.set(l, self.obstacles.modulate(xb.get(l), block.get(l)));
                    }
                    *vb = block.xyz();
                }
            }
            for (xb, vb) in x.iter_mut().zip(&v) {
                let now = xb.xyz();
                let next: [P::V; 3] = std::array::from_fn(|c| now[c] + vb[c] * dt);
                let ok = next[0].is_finite() & next[1].is_finite() & next[2].is_finite();
                *xb = P::from_xyz(std::array::from_fn(|c| P::V::blend(ok, next[c], now[c])));
            }
        }
    }
}

/// The paths of one step's DTWs, one goal per lane: the joined path
/// ζ_{U_{T−(N−1)}→U_T} ⊕ ξ*_{U_T→G} and the reference ζ*_{U_{T−(N−1)}→G}, point-major.
struct Pairs<'a> {
    joined: &'a [Lanes],
    joined_len: &'a [usize],
    reference: &'a [Lanes],
    reference_len: &'a [usize],
}

impl Pairs<'_> {
    fn count(&self) -> usize {
        self.joined_len.len()
    }

    /// Every goal's exact cost.
    fn exact(&self, dtw: &mut DtwLanesScratch, costs: &mut [f64]) {
        dtw_distance_lanes(
            self.joined,
            self.joined_len,
            self.reference,
            self.reference_len,
            dtw,
            costs,
        );
    }

    /// The exact costs of the goals `goals` (indices into the step's goals), gathered into
    /// dense lanes first, written to `costs` at their goals' places.
    fn exact_of(
        &self,
        goals: &[usize],
        scratch: &mut SkipScratch,
        dtw: &mut DtwLanesScratch,
        costs: &mut [f64; MAX_GOALS],
    ) {
        let (from, to) = (blocks_for(self.count()), blocks_for(goals.len()));
        let SkipScratch {
            joined,
            reference,
            joined_len,
            reference_len,
            out,
            ..
        } = scratch;
        let rows = goals.iter().map(|&g| self.joined_len[g]).max().unwrap_or(0);
        let cols = goals
            .iter()
            .map(|&g| self.reference_len[g])
            .max()
            .unwrap_or(0);
        let gather = |path: &[Lanes], points: usize, into: &mut Vec<Lanes>| {
            into.clear();
            into.resize(points * to, Lanes::default());
            for j in 0..points {
                for (l, &g) in goals.iter().enumerate() {
                    let p = path[j * from + g / LANES].get(g % LANES);
                    into[j * to + l / LANES].set(l % LANES, p);
                }
            }
        };
        gather(self.joined, rows, joined);
        gather(self.reference, cols, reference);
        joined_len.clear();
        joined_len.extend(goals.iter().map(|&g| self.joined_len[g]));
        reference_len.clear();
        reference_len.extend(goals.iter().map(|&g| self.reference_len[g]));
        out.clear();
        out.resize(goals.len(), 0.0);
        dtw_distance_lanes(joined, joined_len, reference, reference_len, dtw, out);
        for (&g, &c) in goals.iter().zip(out.iter()) {
            costs[g] = c;
        }
    }
}

/// When a goal's cost bound rules it out (`spd.skip_below`).
///
/// Under eq. 9 with β = −ln ε / C_min a goal of cost C gets P ≤ (prior / p_min) · ε^{C/C_min − 1}
/// (the normaliser holds at least the best goal's prior · 1, and every prior is ≥ p_min).
/// With C ≥ its bound B and C_min ≤ c₁, the least exact cost found so far, that is at most
/// (prior / p_min) · ε^{B/c₁ − 1}; a goal is skipped when this is ≤ δ / count, so that all the
/// skipped goals together held at most δ (they get 0, the others are renormalised).
struct SkipRule {
    /// ln(1/ε) > 0.
    ln_inv_epsilon: f64,
    /// ln(count / (p_min · δ)).
    ln_budget: f64,
}

impl SkipRule {
    fn new(delta: f64, epsilon: f64, priors: &[f64]) -> Self {
        let p_min = priors.iter().copied().fold(f64::INFINITY, f64::min);
        Self {
            ln_inv_epsilon: -epsilon.ln(),
            ln_budget: (priors.len() as f64 / (p_min * delta)).ln(),
        }
    }

    /// Whether a goal of prior `prior` and cost bound `bound` may be skipped once an exact
    /// cost `best` (≥ the least cost of all goals) is known.
    fn skips(&self, bound: f64, prior: f64, best: f64) -> bool {
        // (A budget that is not finite: a prior of 0, which validation refuses.)
        if !(bound.is_finite()
            && best.is_finite()
            && self.ln_inv_epsilon > 0.0
            && self.ln_budget.is_finite())
        {
            return false;
        }
        if best <= 0.0 {
            // β = ∞: every goal of positive cost gets exactly nothing.
            return bound > 0.0;
        }
        self.ln_inv_epsilon * (bound / best - 1.0) >= prior.ln() + self.ln_budget
    }
}

/// Scratch of [`costs_skipping`]: the bounds, the order, and the gathered lanes.
#[derive(Debug, Default)]
struct SkipScratch {
    bounds: Vec<f64>,
    order: Vec<usize>,
    kept: Vec<usize>,
    joined: Vec<Lanes>,
    reference: Vec<Lanes>,
    joined_len: Vec<usize>,
    reference_len: Vec<usize>,
    out: Vec<f64>,
}

impl SkipScratch {
    fn with_capacity(len: usize) -> Self {
        let lanes = blocks_for(MAX_GOALS) * len;
        Self {
            bounds: Vec::with_capacity(MAX_GOALS),
            order: Vec::with_capacity(MAX_GOALS),
            kept: Vec::with_capacity(MAX_GOALS),
            joined: Vec::with_capacity(lanes),
            reference: Vec::with_capacity(lanes),
            joined_len: Vec::with_capacity(MAX_GOALS),
            reference_len: Vec::with_capacity(MAX_GOALS),
            out: Vec::with_capacity(MAX_GOALS),
        }
    }
}

/// Every goal's cost, exactly for those [`SkipRule`] keeps and +∞ (probability 0) for the
/// rest: the goals of the least bounds first (one block, whose least cost is c₁), then the
/// others that c₁ does not rule out. When most goals stay, all are computed in place
/// (gathering them would cost more than it saves), which gives the exact costs bit for bit.
fn costs_skipping(
    pair: &Pairs,
    rule: &SkipRule,
    priors: &[f64],
    scratch: &mut SkipScratch,
    dtw: &mut DtwLanesScratch,
    costs: &mut [f64; MAX_GOALS],
) {
    let count = pair.count();
    scratch.bounds.clear();
    scratch.bounds.resize(count, 0.0);
    dtw_lower_bounds_lanes(
        pair.joined,
        pair.joined_len,
        pair.reference,
        pair.reference_len,
        &mut scratch.bounds,
    );
    let bounds = std::mem::take(&mut scratch.bounds);
    let mut order = std::mem::take(&mut scratch.order);
    order.clear();
    order.extend(0..count);
    order.sort_unstable_by(|&a, &b| bounds[a].total_cmp(&bounds[b]));
    let seed = &order[..LANES.min(count)];
    pair.exact_of(seed, scratch, dtw, costs);
    let best = seed
        .iter()
        .map(|&g| costs[g])
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    let mut kept = std::mem::take(&mut scratch.kept);
    kept.clear();
    for &g in &order[seed.len()..] {
        if !rule.skips(bounds[g], priors[g], best) {
            kept.push(g);
        }
    }
    if 4 * (kept.len() + seed.len()) >= 3 * count {
        pair.exact(dtw, &mut costs[..count]);
    } else {
        for &g in &order[seed.len()..] {
            costs[g] = f64::INFINITY;
        }
        if !kept.is_empty() {
            pair.exact_of(&kept, scratch, dtw, costs);
        }
    }
    scratch.bounds = bounds;
    scratch.order = order;
    scratch.kept = kept;
}

impl GoalPredictor for Spd {
    fn name(&self) -> &'static str {
        "spd"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
        let count = self.slots.count;
        self.blocks = blocks_for(count);
        let cap = self.mirror.capacity();
        self.rollouts = vec![Lanes::default(); cap * self.len * self.blocks];
        self.lengths = vec![1; cap * MAX_GOALS];
        self.joined = vec![Lanes::default(); self.len * self.blocks];
        self.goal_lanes = vec![Lanes::default(); self.blocks];
        for l in 0..self.blocks * LANES {
            let g = self.slots.goals[l.min(count.saturating_sub(1))];
            self.goal_lanes[l / LANES].set(l % LANES, g);
        }
        self.reset();
    }

    fn reset(&mut self) {
        self.mirror.clear();
    }

    fn set_obstacles(&mut self, obstacles: &Obstacles) {
        self.obstacles = *obstacles;
        self.reset();
    }

    fn step(&mut self, window: &Window, out: &mut Posterior) {
        let dt = self.dt(window);
        for i in self.mirror.sync(window).stale(self.mirror.view()) {
            self.compute_slot(i, dt);
        }
        let n = self.mirror.view();
        let count = self.slots.count;
        let mut costs = [f64::INFINITY; MAX_GOALS];
        if n > 0 && count > 0 {
            let (len, blocks) = (self.len, self.blocks);
            let first = self.mirror.slot(0);
            let last = self.mirror.slot(n - 1);
            // ξ*_{U_T→G} without U_T itself, cut so the joined path is no longer than the
            // stored rollouts (a model-following user then scores exactly zero).
            let room = len.saturating_sub(n);
            let mut joined_len = [0usize; MAX_GOALS];
            let mut reference_len = [0usize; MAX_GOALS];
            for g in 0..count {
                let tail_len = self.lengths[last * MAX_GOALS + g];
                joined_len[g] = n + (tail_len - 1).min(room);
                reference_len[g] = self.lengths[first * MAX_GOALS + g];
            }
            let widest = joined_len[..count].iter().copied().max().unwrap_or(n);
            for (i, point) in self.joined[..n * blocks]
                .chunks_exact_mut(blocks)
                .enumerate()
            {
                point.fill(Lanes::splat(self.mirror.get(i).position));
            }
            let tail = &self.rollouts[(last * len + 1) * blocks..];
            self.joined[n * blocks..widest * blocks]
                .copy_from_slice(&tail[..(widest - n) * blocks]);
            let reference = &self.rollouts[first * len * blocks..(first + 1) * len * blocks];
            let pair = Pairs {
                joined: &self.joined,
                joined_len: &joined_len[..count],
                reference,
                reference_len: &reference_len[..count],
            };
            match self.cfg.skip_below {
                delta if delta > 0.0 && count > LANES => {
                    let priors = &self.slots.priors[..count];
                    let rule = SkipRule::new(delta, self.epsilon, priors);
                    let (skip, dtw) = (&mut self.skip, &mut self.dtw);
                    costs_skipping(&pair, &rule, priors, skip, dtw, &mut costs);
                }
                _ => pair.exact(&mut self.dtw, &mut costs[..count]),
            }
        }
        max_entropy(&costs[..count], &self.slots.priors, self.epsilon, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{Component, RolloutOptions, SedsParams};
    use crate::intent::Observation;

    fn spiral() -> Arc<Gmr> {
        let w = 1.0;
        let p = SedsParams {
            dim: 2,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 2],
                sigma_x: vec![1.0, 0.0, 0.0, 1.0],
                a: vec![-2.0, -2.0 * w, 2.0 * w, -2.0],
            }],
        };
        Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
    }

    #[test]
    fn model_following_user_scores_zero_for_its_goal() {
        let gmr = spiral();
        let goals = [DVec3::new(0.3, 0.1, 0.0), DVec3::new(-0.3, 0.2, 0.0)];
        let cfg = PredictorConfig {
            window: 6,
            ..Default::default()
        };
        let mut spd = Spd::new(&cfg, gmr.clone());
        spd.set_goals(&goals);
        let opts = RolloutOptions {
            dt: 0.02,
            tolerance: 0.0,
            max_steps: 29,
        };
        let path = gmr
            .rollout(DVec3::new(0.0, -0.5, 0.0), goals[0], &opts)
            .points;
        let mut w = Window::new(6);
        let mut out = Posterior::default();
        for (s, p) in path.iter().enumerate() {
            w.push(Observation {
                seq: s as u64,
                time: s as f64 * 0.02,
                position: *p,
                velocity: gmr.velocity_towards(*p, goals[0]),
            });
            spd.step(&w, &mut out);
        }
        assert_eq!(out.best, Some(0));
        assert!(out.costs[0] < 1e-9, "{}", out.costs[0]);
        assert!(out.costs[1] > 1e-3);
        // Cached rollouts give the same costs as a fresh predictor on the same window.
        let mut fresh = Spd::new(&cfg, gmr);
        fresh.set_goals(&goals);
        let mut out2 = Posterior::default();
        fresh.step(&w, &mut out2);
        for g in 0..2 {
            assert!((out.costs[g] - out2.costs[g]).abs() < 1e-12);
        }
    }

    /// A hand that follows f̂ towards `target` with a sideways wobble (and `z_wobble` of it
    /// up and down), one observation per 20 ms: the wavering approach the skipping and the
    /// build tests drive SPD with.
    struct WaveringHand {
        gmr: Arc<Gmr>,
        target: DVec3,
        z_wobble: f64,
        x: DVec3,
        seq: u64,
    }

    impl WaveringHand {
        fn new(gmr: &Arc<Gmr>, target: DVec3, z_wobble: f64) -> Self {
            Self {
                gmr: gmr.clone(),
                target,
                z_wobble,
                x: DVec3::new(0.1, -0.4, 0.05),
                seq: 0,
            }
        }

        /// Moves one step and pushes its observation into `w`; returns the step's number.
        fn step(&mut self, w: &mut Window) -> u64 {
            let s = self.seq;
            let t = s as f64 * 0.02;
            let wobble =
                DVec3::new((7.0 * t).sin(), (3.0 * t).cos(), self.z_wobble * t.sin()) * 0.05;
            let v = self.gmr.velocity_towards(self.x, self.target) + wobble;
            self.x += v * 0.02;
            w.push(Observation {
                seq: s,
                time: t,
                position: self.x,
                velocity: v,
            });
            self.seq += 1;
            s
        }
    }

    /// Skipping the goals that their bounds rule out moves no probability by more than
    /// `skip_below`, keeps the other costs bit for bit, and does skip (in a goal-rich scene,
    /// with a wavering hand).
    #[test]
    fn skipping_improbable_goals_leaves_the_posterior_within_its_bound() {
        let gmr = crate::intent::sdd::tests::radial();
        let goals: Vec<DVec3> = (0..128)
            .map(|i| DVec3::new(0.05 * (i % 16) as f64 - 0.375, 0.05 * (i / 16) as f64, 0.0))
            .collect();
        let exact_cfg = PredictorConfig {
            spd: SpdConfig {
                skip_below: 0.0,
                ..SpdConfig::default()
            },
            ..Default::default()
        };
        let skip_cfg = PredictorConfig::default();
        assert_eq!(skip_cfg.spd.skip_below, 1e-6);
        let (mut exact, mut skipping) = (
            Spd::new(&exact_cfg, gmr.clone()),
            Spd::new(&skip_cfg, gmr.clone()),
        );
        exact.set_goals(&goals);
        skipping.set_goals(&goals);
        let target = goals[37];
        let mut w = Window::new(skip_cfg.window);
        let (mut a, mut b) = (Posterior::default(), Posterior::default());
        let mut hand = WaveringHand::new(&gmr, target, 0.0);
        let mut skipped = 0;
        for _ in 0..150 {
            let s = hand.step(&mut w);
            exact.step(&w, &mut a);
            skipping.step(&w, &mut b);
            assert_eq!(a.best, b.best, "step {s}");
            for g in 0..goals.len() {
                let dp = (a.probabilities[g] - b.probabilities[g]).abs();
                assert!(dp <= 1e-6, "step {s}, goal {g}: ΔP {dp:e}");
                if b.costs[g].is_finite() {
                    assert_eq!(
                        a.costs[g].to_bits(),
                        b.costs[g].to_bits(),
                        "step {s}, goal {g}"
                    );
                } else {
                    skipped += 1;
                    assert!(a.probabilities[g] <= 1e-6, "step {s}, goal {g}");
                }
            }
            assert!((a.confidence - b.confidence).abs() <= 2e-6, "step {s}");
        }
        assert!(skipped > 150 * 64, "only {skipped} goal-steps skipped");
    }

    /// The AVX-512 build of the rollouts, DTWs and bounds gives the AVX2+FMA build's
    /// posterior bit for bit: the embedded 5-component model, 128 goals (so goals are skipped
    /// and others computed exactly), a wavering hand, each step run in both builds. Where the
    /// processor has no AVX-512 both runs take the AVX2+FMA build and the test says so.
    #[test]
    fn the_avx512_build_gives_the_avx2_builds_posterior_bit_for_bit() {
        // 128 goals take only sixteen-goal rollouts; 27 take one of each width (16 + 8 + 3).
        for count in [128, 27] {
            avx512_matches_avx2_at(count);
        }
    }

    fn avx512_matches_avx2_at(count: usize) {
        use crate::behavior::simd::{isa, limit_isa, Isa};
        let model = crate::behavior::Model::from_json(
            crate::DEFAULT_MODEL_JSON,
            std::path::Path::new("model.json"),
        )
        .unwrap();
        let gmr = Arc::new(model.gmr().clone());
        if isa() < Isa::Avx512 {
            eprintln!("no AVX-512 here: both runs take the {:?} build", isa());
        }
        let goals: Vec<DVec3> = (0..count)
            .map(|i| DVec3::new(0.05 * (i % 16) as f64 - 0.375, 0.05 * (i / 16) as f64, 0.1))
            .collect();
        let cfg = PredictorConfig::default();
        let (mut wide, mut narrow) = (Spd::new(&cfg, gmr.clone()), Spd::new(&cfg, gmr.clone()));
        wide.set_goals(&goals);
        narrow.set_goals(&goals);
        let target = goals[count / 3];
        let mut w = Window::new(cfg.window);
        let (mut a, mut b) = (Posterior::default(), Posterior::default());
        let mut hand = WaveringHand::new(&gmr, target, 0.5);
        for _ in 0..120 {
            let s = hand.step(&mut w);
            limit_isa(Isa::Avx512);
            wide.step(&w, &mut a);
            limit_isa(Isa::Avx2Fma);
            narrow.step(&w, &mut b);
            limit_isa(Isa::Avx512);
            for g in 0..goals.len() {
                assert_eq!(
                    a.costs[g].to_bits(),
                    b.costs[g].to_bits(),
                    "{count} goals, step {s}, goal {g}"
                );
                assert_eq!(
                    a.probabilities[g].to_bits(),
                    b.probabilities[g].to_bits(),
                    "{count} goals, step {s}, goal {g}"
                );
            }
        }
    }
}
