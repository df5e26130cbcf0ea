//! Likelihood: the goal under which the window's observations are most probable according to
//! the learned motion itself, P(G | ζ) ∝ P(G) Π_t p(ξ_t − G, ξ̇_t) (not in the paper).
//!
//! Why: SDD and SPD only ask the model's *regression* f̂ where to go, and f̂ answers
//! everywhere, also far from every demonstration, where it is an extrapolation. On real
//! motion that is where they fail: a distractor whose translated field happens to point
//! along the hand's motion scores as well as the true goal. The model also holds a
//! *density*, the GMM of positions p(ξ) = Σ_k π_k N(ξ; μ_ξ^k, Σ_ξ^k) that the regression
//! weights come from: relative to the true goal the hand is where the demonstrations went,
//! relative to a wrong one it usually is not. This predictor uses both halves of a joint
//! density of the observation:
//!
//! p(ξ, ξ̇ | G) = p(ξ − G) · vMF(ξ̇/|ξ̇| ; f̂(ξ − G)/|f̂|, κ)
//!
//! - the position density with an outlier floor: ln(p(ξ − G) + p_R), with p_R the heaviest
//!   component's density at Mahalanobis radius R, so a point far from the learned motion
//!   relative to every goal leaves them all at the floor instead of comparing the far
//!   tails of Gaussians (whose ratio is arbitrary there);
//! - a von Mises–Fisher density of the observed direction about the model's, whose log is
//!   κ cos θ + const, so the direction term is κ times SDD's 1 − cos θ (eq. 8, with the same
//!   rules for directions that are undefined: that sample adds κ for every such goal).
//!
//! The cost is the negative log likelihood of the window, C_G = Σ_t [−ln(p + p_R) + κ (1 −
//! cos θ_t)], and the posterior is Bayes' rule, P(G) ∝ P(G) e^{−(C_G − C_min)} (no ε: the
//! costs are log-probabilities already). Costs may be negative; only differences matter, and
//! they are the same in millimetres and metres (a change of units shifts every ln p equally).
//! The settings (κ, R, the form and its options) are chosen by leave-shapes-out
//! cross-validation on LASA (`intent_learners`). Each observation's terms are computed once, when it enters the
//! window; a step allocates nothing.
//!
//! The default is a mixture instead of that product (`inside_from_model`): each observation
//! is explained either by the demonstrations or by an "outside" component,
//!
//! p(ξ, ξ̇ | G) = p(ξ − G) · vMF(ξ̇/|ξ̇| ; f̂, κ_in) + p_R · vMF(ξ̇/|ξ̇| ; f̂, κ),
//!
//! with each vMF density normalised (`vmf.rs`) and κ_in the concentration of the model's own
//! training directions about f̂, fitted from its recorded training ė (maximum likelihood,
//! mean cos θ = 1 − ė). Why: being where the demonstrations were is evidence for a goal
//! only if the hand also moves as they did there, and how closely "as they did" is a
//! property of the fit, known from learning. In the product form a place inside one goal's
//! demonstrations gives that goal up to R²/2 nats per observation whatever the direction:
//! in `two-bins`, whose cubes lie outside the demonstrations' start region relative to the
//! bin they go to and inside it relative to the other bin, the position then points to the
//! wrong bin for much of the approach. In the mixture, a hand inside a goal's
//! demonstrations but moving across their directions is explained by the outside
//! component, whose position term is the floor for every goal, and the directions decide;
//! a loosely fitted model (low κ_in) keeps more of the position evidence, because its own
//! directions are no better. On LASA the fitted mixture is as accurate as the product, and
//! leave-shapes-out cross-validation chooses it; fixed κ_in of 16 and more cost SEDS models
//! accuracy there (docs/design-notes.md).
//!
//! Both forms may also weigh the hand's speed (`speed_spread`, on by default): each
//! observation's density gains a log-normal factor of its speed s about the model's speed m
//! at the same place relative to G, LN(max(s, s₀); ln max(m, s₀), σ_s). A direction says
//! where a goal lies but not how far: a stable field's speed fades towards its goal, so a
//! hand slowing to rest is arriving at the goal it is next to, not heading for one 20 cm
//! away whose field there is fast. Without it, the jitter of a hand settling at one goal
//! pointed at a neighbour often enough to give it probability 1 (docs/design-notes.md).
//!
//! The product form's two ways to let directions overrule positions remain options and
//! cross-validated candidates, off because LASA does not choose them: a cap L on one
//! observation's position evidence (`evidence_cap`: no goal's position term more than L
//! above the best goal's), and a gate (`gate_position`) that credits a goal with its
//! density above the floor only in proportion to max(cos θ, 0). A mixture that used the
//! density only to weight the direction evidence (an outlier model for the direction) was
//! worse on both LASA and two-bins, so it was not kept.

use std::sync::Arc;

use glam::DVec3;

use super::config::{LikelihoodConfig, PredictorConfig, SddConfig};
use super::goal_slots::GoalSlots;
use super::mirror::Mirror;
use super::posterior::softmin;
use super::sdd::deviation;
use super::vmf::{concentration_from_mean_cos, log_normaliser};
use super::{GoalPredictor, Posterior, Window, MAX_GOALS};
use crate::assist::Obstacles;
use crate::behavior::{Gmr, Lanes, LANES};

pub struct Likelihood {
    gmr: Arc<Gmr>,
    cfg: LikelihoodConfig,
    sdd: SddConfig,
    /// ln p_R, the density floor: the heaviest component's log weight less ½R².
    log_floor: f64,
    /// The mixture's two log constants, when `inside_concentration` is set: ln C_d(κ_in)
    /// of the inside component and ln p_R + ln C_d(κ) of the outside one.
    mixture: Option<Mixture>,
    slots: GoalSlots,
    mirror: Mirror,
    /// terms[slot * MAX_GOALS + g]: the negative log likelihood of the observation in
    /// `slot` under goal g.
    terms: Vec<f64>,
    /// The field is modulated round these ([`GoalPredictor::set_obstacles`]).
    obstacles: Obstacles,
}

impl Likelihood {
    pub fn new(cfg: &PredictorConfig, gmr: Arc<Gmr>) -> Self {
        let mirror = Mirror::new(cfg.window);
        let terms = vec![0.0; mirror.capacity() * MAX_GOALS];
        let r = cfg.likelihood.outlier_radius;
        let log_floor = gmr.peak_log_weight() - 0.5 * r * r;
        let l = &cfg.likelihood;
        let fitted = l
            .inside_from_model
            .then(|| gmr.train_edot())
            .flatten()
            .map(|edot| concentration_from_mean_cos(gmr.dim(), 1.0 - edot));
        let mixture = fitted.or(l.inside_concentration).map(|inside| Mixture {
            inside,
            inside_log_c: log_normaliser(gmr.dim(), inside),
            outside_log_c: log_floor + log_normaliser(gmr.dim(), l.concentration),
            none_log_density: log_floor + log_normaliser(gmr.dim(), 0.0),
        });
        Self {
            log_floor,
            mixture,
            gmr,
            cfg: cfg.likelihood,
            sdd: cfg.sdd,
            slots: GoalSlots::new(cfg.priors.clone()),
            mirror,
            terms,
            obstacles: Obstacles::none(),
        }
    }

    fn compute_slot(&mut self, i: usize) {
        let o = *self.mirror.get(i);
        let slot = self.mirror.slot(i);
        let row = &mut self.terms[slot * MAX_GOALS..(slot + 1) * MAX_GOALS];
        let count = self.slots.count;
        let mut positions = [0.0; MAX_GOALS];
        let pos = Lanes::splat(o.position);
        // The hand's speed is the observation's, the same against every goal.
        let hand_speed = o.velocity.length();
        for (b, goals) in self.slots.goals[..count].chunks(LANES).enumerate() {
            let mut g = Lanes::splat(goals[goals.len() - 1]);
            for (l, goal) in goals.iter().enumerate() {
                g.set(l, *goal);
            }
            let f = self.gmr.velocity_lanes(&pos.sub(&g));
            for (l, goal) in goals.iter().enumerate() {
                let density = self.gmr.log_density(o.position - *goal);
                // The direction and speed the operator is expected to move in, round any
                // obstacle; where they are expected to be stays the model's.
                let f = self.obstacles.modulate(o.position, f.get(l));
                let dev = deviation(&self.sdd, &o, f);
                let speed = speed_term(&self.cfg, hand_speed, f.length());
                if let Some(m) = &self.mixture {
                    let cos = 1.0 - dev;
                    row[b * LANES + l] = speed
                        + neg_log_floored(
                            density + m.inside_log_c + m.inside * cos,
                            m.outside_log_c + self.cfg.concentration * cos,
                        );
                    continue;
                }
                let position = neg_log_floored(density, self.log_floor);
                positions[b * LANES + l] = if self.cfg.gate_position {
                    gated(position, self.log_floor, dev)
                } else {
                    position
                };
                row[b * LANES + l] = speed + self.cfg.concentration * dev;
            }
        }
        if self.mixture.is_some() {
            return;
        }
        cap_evidence(&mut positions[..count], self.cfg.evidence_cap);
        for (t, p) in row[..count].iter_mut().zip(&positions[..count]) {
            *t += p;
        }
    }
}

/// The negative log of the speed factor, (ln(max(s, s₀) / max(m, s₀)))² / 2σ_s², for the
/// hand's speed s and the model's m (its constant, the same for every goal, left out); 0
/// without `speed_spread`. A non-finite speed says nothing (0).
#[inline]
fn speed_term(cfg: &LikelihoodConfig, hand: f64, model: f64) -> f64 {
    // 0 is "off" too: a config file cannot write `None` (a missing field takes the default).
    let Some(sigma) = cfg.speed_spread.filter(|s| *s > 0.0) else {
        return 0.0;
    };
    let s0 = cfg.rest_speed;
    let r = (hand.max(s0) / model.max(s0)).ln();
    if r.is_finite() {
        r * r / (2.0 * sigma * sigma)
    } else {
        0.0
    }
}

/// The constants of the two-component density p(ξ − G) · vMF(κ_in) + p_R · vMF(κ).
struct Mixture {
    /// κ_in.
    inside: f64,
    inside_log_c: f64,
    outside_log_c: f64,
    /// ln of one observation's density under "none of the goals": the floor p_R and a
    /// uniform direction.
    none_log_density: f64,
}

/// c(G*) = P(G*) − max(P(G₂), P(none)) over the goals and "none" (prior ν, window cost
/// `none_cost`), with `out` already holding the goals' posterior given that one is meant.
/// P(none) = ν e^{−β C_none} / (ν e^{−β C_none} + (1 − ν) Σ_G P(G) e^{−β C_G}), in logs.
fn confidence_against_none(
    costs: &[f64],
    priors: &[f64],
    none_cost: f64,
    nu: f64,
    beta: f64,
    out: &Posterior,
) -> f64 {
    let Some(best) = out.best else {
        return 0.0;
    };
    let c_min = costs
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .fold(f64::INFINITY, f64::min);
    if !(c_min.is_finite() && none_cost.is_finite()) {
        return out.confidence;
    }
    let goals: f64 = costs
        .iter()
        .zip(priors)
        .filter(|(c, _)| c.is_finite())
        .map(|(c, p)| p * (-beta * (c - c_min)).exp())
        .sum();
    // ln of the goals' joint mass against ln of none's.
    let ln_goals = (1.0 - nu).ln() + goals.ln() - beta * c_min;
    let ln_none = nu.ln() - beta * none_cost;
    let none = 1.0 / (1.0 + (ln_goals - ln_none).exp());
    if !none.is_finite() {
        return out.confidence;
    }
    let p_best = out.probabilities[best] * (1.0 - none);
    let runner_up = (0..out.count)
        .filter(|&g| g != best)
        .map(|g| out.probabilities[g])
        .fold(0.0, f64::max)
        * (1.0 - none);
    (p_best - runner_up.max(none)).clamp(0.0, 1.0)
}

/// The position term with its gain over the floor, −ln p_R − term ≥ 0, weighted by the
/// direction's agreement max(cos θ, 0) = max(1 − deviation, 0).
fn gated(term: f64, log_floor: f64, deviation: f64) -> f64 {
    let gain = (-log_floor - term).max(0.0);
    -log_floor - gain * (1.0 - deviation).max(0.0)
}

/// Bounds one observation's position evidence: every goal's term at most `cap` above the
/// best goal's (a bounded log-likelihood ratio); `None` leaves the terms as they are.
fn cap_evidence(terms: &mut [f64], cap: Option<f64>) {
    let Some(cap) = cap else { return };
    let best = terms.iter().copied().fold(f64::INFINITY, f64::min);
    if !best.is_finite() {
        return;
    }
    for t in terms {
        *t = t.min(best + cap);
    }
}

/// −ln(e^a + e^floor), computed without overflow; a NaN or −∞ density is the floor alone.
fn neg_log_floored(log_density: f64, log_floor: f64) -> f64 {
    let a = if log_density.is_nan() {
        f64::NEG_INFINITY
    } else {
        log_density
    };
    let hi = a.max(log_floor);
    let lo = a.min(log_floor);
    -(hi + (lo - hi).exp().ln_1p())
}

impl GoalPredictor for Likelihood {
    fn name(&self) -> &'static str {
        "likelihood"
    }

    fn set_goals(&mut self, goals: &[DVec3]) {
        self.slots.set(goals);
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
        for i in self.mirror.sync(window).stale(self.mirror.view()) {
            self.compute_slot(i);
        }
        let count = self.slots.count;
        let costs = self.mirror.sum_in_view(&self.terms, count);
        // Bayes' rule on log likelihoods, the evidence weighted by β (`evidence_weight`).
        let beta = self.cfg.evidence_weight;
        softmin(&costs[..count], &self.slots.priors, beta, out);
        let none = self.cfg.none_prior.filter(|&nu| nu > 0.0);
        if let (Some(nu), Some(m)) = (none, &self.mixture) {
            let none_cost = -(m.none_log_density) * self.mirror.view() as f64;
            out.confidence = confidence_against_none(
                &costs[..count],
                &self.slots.priors[..count],
                none_cost,
                nu,
                beta,
                out,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::behavior::{Component, SedsParams};
    use crate::intent::Observation;

    /// f̂(ξ) = −ξ, demonstrations within about `spread` of the origin.
    fn narrow(spread: f64) -> Arc<Gmr> {
        let v = spread * spread;
        let p = SedsParams {
            dim: 3,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 3],
                sigma_x: vec![v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v],
                a: vec![-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0],
            }],
        };
        Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")))
    }

    /// Eight observations at x = 1, inside goal 0's demonstrations when goal 0 is at x = 1
    /// (`narrow`), drifting down by 1 cm a step and moving with `velocity`.
    fn inside_goal_0_moving(velocity: DVec3) -> Vec<(DVec3, DVec3)> {
        (0..8)
            .map(|s| (DVec3::new(1.0, -0.01 * s as f64, 0.0), velocity))
            .collect()
    }

    /// The product form with κ = 4, R = 6, which the tests of its terms are written for.
    fn product(window: usize) -> PredictorConfig {
        PredictorConfig {
            window,
            likelihood: LikelihoodConfig {
                concentration: 4.0,
                outlier_radius: 6.0,
                inside_from_model: false,
                speed_spread: None,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    fn run(
        cfg: &PredictorConfig,
        gmr: Arc<Gmr>,
        goals: &[DVec3],
        obs: &[(DVec3, DVec3)],
    ) -> Posterior {
        let mut pred = Likelihood::new(cfg, gmr);
        pred.set_goals(goals);
        let mut w = Window::new(cfg.window);
        let mut out = Posterior::default();
        for (s, (p, v)) in obs.iter().enumerate() {
            w.push(Observation {
                seq: s as u64,
                time: s as f64 * 0.02,
                position: *p,
                velocity: *v,
            });
            pred.step(&w, &mut out);
        }
        out
    }

    /// The costs are the window's summed −ln(p + p_R) + κ(1 − cos), and the posterior is
    /// Bayes' rule on them.
    #[test]
    fn costs_are_the_negative_log_likelihood_of_the_window() {
        let cfg = PredictorConfig {
            window: 4,
            likelihood: LikelihoodConfig {
                concentration: 2.5,
                outlier_radius: 3.0,
                evidence_cap: None,
                gate_position: false,
                inside_concentration: None,
                inside_from_model: false,
                evidence_weight: 1.0,
                speed_spread: None,
                rest_speed: 0.02,
                none_prior: None,
            },
            ..Default::default()
        };
        let gmr = narrow(0.5);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs: Vec<(DVec3, DVec3)> = (0..7)
            .map(|s| {
                let p = DVec3::new(0.1 * s as f64, 0.2, 0.0);
                (p, DVec3::new(1.0, -0.3 + 0.05 * s as f64, 0.0))
            })
            .collect();
        let out = run(&cfg, gmr.clone(), &goals, &obs);
        let floor = gmr.peak_log_weight() - 4.5;
        for (g, goal) in goals.iter().enumerate() {
            let mut c = 0.0;
            for (p, v) in &obs[3..] {
                let density = gmr.log_density(*p - *goal);
                let f = gmr.velocity(*p - *goal);
                let cos = f.dot(*v) / (f.length() * v.length());
                c += -(density.exp() + floor.exp()).ln() + 2.5 * (1.0 - cos);
            }
            assert!(
                (out.costs[g] - c).abs() < 1e-9,
                "goal {g}: {} vs {c}",
                out.costs[g]
            );
        }
        let odds = (out.costs[1] - out.costs[0]).exp();
        assert!((out.probabilities[0] / out.probabilities[1] - odds).abs() < 1e-6 * odds);
        // β weighs the evidence: the same costs, the odds raised to β, the best goal kept.
        let tempered = PredictorConfig {
            likelihood: LikelihoodConfig {
                evidence_weight: 0.25,
                ..cfg.likelihood
            },
            ..cfg.clone()
        };
        let t = run(&tempered, gmr, &goals, &obs);
        assert_eq!(t.costs, out.costs);
        assert_eq!(t.best, out.best);
        let want = odds.powf(0.25);
        assert!((t.probabilities[0] / t.probabilities[1] - want).abs() < 1e-9 * want);
        assert!(t.confidence < out.confidence);
        for bad in [0.0, -0.5, 1.5, f64::NAN] {
            let c = PredictorConfig {
                likelihood: LikelihoodConfig {
                    evidence_weight: bad,
                    ..cfg.likelihood
                },
                ..cfg.clone()
            };
            let e = c.validate().expect_err("refused");
            assert!(
                e.to_string().contains("likelihood.evidence_weight"),
                "{bad}: {e}"
            );
        }
    }

    /// Where the hand is, relative to each goal, decides when the directions cannot: moving
    /// straight along x passes both goals' fields in the same direction, but only relative
    /// to the first goal is the hand where the demonstrations were.
    #[test]
    fn the_goal_the_demonstrations_fit_wins_when_directions_agree() {
        let cfg = product(6);
        let gmr = narrow(0.3);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(1.8, 0.0, 0.0)];
        let obs: Vec<(DVec3, DVec3)> = (0..10)
            .map(|s| (DVec3::new(0.6 + 0.02 * s as f64, 0.0, 0.0), DVec3::X))
            .collect();
        let out = run(&cfg, gmr, &goals, &obs);
        assert_eq!(out.best, Some(0));
        assert!(out.confidence > 0.99, "{}", out.confidence);
    }

    /// Far from the learned motion relative to every goal, all positions sit at the floor
    /// and the direction decides; with κ = 0 nothing decides and the goals tie.
    #[test]
    fn outliers_leave_the_decision_to_the_direction() {
        let mut cfg = product(6);
        let gmr = narrow(0.01);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs: Vec<(DVec3, DVec3)> = (0..8)
            .map(|s| {
                (
                    DVec3::new(-5.0, -5.0 + 0.01 * s as f64, 0.0),
                    DVec3::new(5.0, 6.0, 0.0),
                )
            })
            .collect();
        let out = run(&cfg, gmr.clone(), &goals, &obs);
        assert_eq!(out.best, Some(1));
        cfg.likelihood.concentration = 0.0;
        let out = run(&cfg, gmr, &goals, &obs);
        assert!(out.confidence < 1e-9, "{}", out.confidence);
    }

    /// With a cap L, one observation's position terms differ by at most L between goals,
    /// so a window of N observations whose directions favour another goal by more than N·L
    /// in total is decided by the directions.
    #[test]
    fn the_cap_bounds_what_positions_say() {
        let mut t = [3.0, 10.0, 4.0, f64::INFINITY];
        cap_evidence(&mut t, Some(2.0));
        assert_eq!(t, [3.0, 5.0, 4.0, 5.0]);
        let mut u = [3.0, 10.0];
        cap_evidence(&mut u, None);
        assert_eq!(u, [3.0, 10.0]);
        // Positions favour goal 0 (inside the demonstrations relative to it only), the
        // direction favours goal 1: uncapped the position wins, capped the direction does.
        let gmr = narrow(0.05);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs = inside_goal_0_moving(DVec3::new(-1.0, 1.0, 0.0));
        let mut cfg = product(6);
        assert_eq!(run(&cfg, gmr.clone(), &goals, &obs).best, Some(0));
        cfg.likelihood.evidence_cap = Some(0.5);
        let out = run(&cfg, gmr, &goals, &obs);
        assert_eq!(out.best, Some(1));
        let spread = (out.costs[0] - out.costs[1]).abs();
        assert!(spread > 0.0, "{spread}");
    }

    /// Gated, a goal gains its density above the floor in proportion to cos θ: all of it
    /// along the model's direction, none across or against it, and never below the floor.
    #[test]
    fn the_gate_weights_the_gain_by_the_direction() {
        let floor = -8.0;
        assert_eq!(gated(2.0, floor, 0.0), 2.0);
        assert_eq!(gated(2.0, floor, 0.5), 5.0);
        assert_eq!(gated(2.0, floor, 1.0), 8.0);
        assert_eq!(gated(2.0, floor, 2.0), 8.0);
        assert_eq!(gated(8.0, floor, 0.0), 8.0);
        // A hand inside goal 0's demonstrations but moving across goal 0's field (+y there)
        // and within 45° of goal 1's: ungated the position wins, gated the direction does.
        let gmr = narrow(0.05);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs = inside_goal_0_moving(DVec3::new(-1.0, 0.0, 0.0));
        let mut cfg = product(6);
        cfg.likelihood.concentration = 1.0;
        assert_eq!(run(&cfg, gmr.clone(), &goals, &obs).best, Some(0));
        cfg.likelihood.gate_position = true;
        assert_eq!(run(&cfg, gmr, &goals, &obs).best, Some(1));
    }

    /// The mixture's cost per observation is −ln(p · C(κ_in) e^{κ_in cos} + p_R · C(κ)
    /// e^{κ cos}), the 2-D constants being von Mises'.
    #[test]
    fn the_mixture_costs_are_its_negative_log_density() {
        let mut cfg = product(4);
        cfg.likelihood.concentration = 2.0;
        cfg.likelihood.outlier_radius = 3.0;
        cfg.likelihood.inside_concentration = Some(12.0);
        let p = SedsParams {
            dim: 2,
            components: vec![Component {
                prior: 1.0,
                mu_x: vec![0.0; 2],
                sigma_x: vec![0.25, 0.0, 0.0, 0.25],
                a: vec![-1.0, 0.0, 0.0, -1.0],
            }],
        };
        let gmr = Arc::new(Gmr::new(&p).unwrap_or_else(|e| panic!("{e}")));
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs: Vec<(DVec3, DVec3)> = (0..6)
            .map(|s| {
                let p = DVec3::new(0.1 * s as f64, 0.2, 0.0);
                (p, DVec3::new(1.0, -0.3 + 0.05 * s as f64, 0.0))
            })
            .collect();
        let out = run(&cfg, gmr.clone(), &goals, &obs);
        let floor = gmr.peak_log_weight() - 4.5;
        let (c_in, c_out) = (log_normaliser(2, 12.0), log_normaliser(2, 2.0));
        for (g, goal) in goals.iter().enumerate() {
            let mut c = 0.0;
            for (p, v) in &obs[2..] {
                let f = gmr.velocity(*p - *goal);
                let cos = f.dot(*v) / (f.length() * v.length());
                let inside = (gmr.log_density(*p - *goal) + c_in + 12.0 * cos).exp();
                let outside = (floor + c_out + 2.0 * cos).exp();
                c += -(inside + outside).ln();
            }
            assert!(
                (out.costs[g] - c).abs() < 1e-9,
                "goal {g}: {} vs {c}",
                out.costs[g]
            );
        }
    }

    /// With κ_in = κ the mixture is the product (p + p_R) · vMF(κ): the same posterior.
    #[test]
    fn equal_concentrations_give_the_product() {
        let mut cfg = product(5);
        let gmr = narrow(0.4);
        let goals = [
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
            DVec3::new(0.5, 0.5, 0.3),
        ];
        let obs: Vec<(DVec3, DVec3)> = (0..9)
            .map(|s| {
                let p = DVec3::new(0.05 * s as f64, 0.3, 0.1);
                (p, DVec3::new(1.0, -0.2, 0.1 * s as f64))
            })
            .collect();
        let product = run(&cfg, gmr.clone(), &goals, &obs);
        cfg.likelihood.inside_concentration = Some(cfg.likelihood.concentration);
        let mixture = run(&cfg, gmr, &goals, &obs);
        for g in 0..3 {
            let (a, b) = (product.probabilities[g], mixture.probabilities[g]);
            assert!((a - b).abs() < 1e-9, "goal {g}: {a} vs {b}");
        }
        assert_eq!(product.best, mixture.best);
    }

    /// A hand inside goal 0's demonstrations (whose field there points along +y) but moving
    /// almost across it, nearer goal 1's direction: the product lets the position win; the
    /// mixture with sharp inside directions explains the observation by its outside
    /// component for goal 0 and follows the direction.
    #[test]
    fn the_mixture_lets_directions_decide_where_the_hand_moves_otherwise() {
        let gmr = narrow(0.05);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs = inside_goal_0_moving(DVec3::new(-1.0, 0.2, 0.0));
        let mut cfg = product(6);
        cfg.likelihood.concentration = 2.0;
        assert_eq!(run(&cfg, gmr.clone(), &goals, &obs).best, Some(0));
        cfg.likelihood.inside_concentration = Some(32.0);
        assert_eq!(run(&cfg, gmr.clone(), &goals, &obs).best, Some(1));
        // And where the hand moves as goal 0's demonstrations did, inside them, the
        // mixture keeps the position's evidence: goal 0 wins.
        let along: Vec<(DVec3, DVec3)> = (0..8)
            .map(|s| (DVec3::new(1.08 - 0.005 * s as f64, 0.0, 0.0), -DVec3::X))
            .collect();
        let out = run(&cfg, gmr, &goals, &along);
        assert_eq!(out.best, Some(0));
        assert!(out.confidence > 0.99, "{}", out.confidence);
    }

    /// With `inside_from_model` κ_in is the concentration fitted to the model's training ė,
    /// and a model without one falls back to the configured form.
    #[test]
    fn the_inside_concentration_comes_from_the_model() {
        let edot = 0.02;
        let fitted = concentration_from_mean_cos(3, 1.0 - edot);
        assert!(fitted > 40.0 && fitted < 60.0, "{fitted}");
        let with = Arc::new((*narrow(0.05)).clone().with_train_edot(Some(edot)));
        let without = narrow(0.05);
        let goals = [DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 1.0, 0.0)];
        let obs = inside_goal_0_moving(DVec3::new(-1.0, 0.5, 0.0));
        let mut from_model = product(6);
        from_model.likelihood.inside_from_model = true;
        let mut fixed = product(6);
        fixed.likelihood.inside_concentration = Some(fitted);
        let a = run(&from_model, with.clone(), &goals, &obs);
        let b = run(&fixed, with.clone(), &goals, &obs);
        assert_eq!(a.costs, b.costs);
        let c = run(&from_model, without.clone(), &goals, &obs);
        let d = run(&product(6), without, &goals, &obs);
        assert_eq!(c.costs, d.costs);
        // The fitted mixture follows the direction here; the product follows the position.
        assert_eq!(a.best, Some(1));
        assert_eq!(run(&product(6), with, &goals, &obs).best, Some(0));
    }

    #[test]
    fn the_floor_is_a_soft_maximum() {
        assert!((neg_log_floored(0.0, f64::NEG_INFINITY) - 0.0).abs() < 1e-15);
        assert!((neg_log_floored(0.0, 0.0) + std::f64::consts::LN_2).abs() < 1e-15);
        assert_eq!(neg_log_floored(f64::NAN, -3.0), 3.0);
        assert_eq!(neg_log_floored(f64::NEG_INFINITY, -3.0), 3.0);
        assert!((neg_log_floored(-1000.0, -3.0) - 3.0).abs() < 1e-12);
    }

    /// A hand at rest 8 mm from goal 0, jittering towards goal 1 (20 cm away; positions
    /// say nothing, the demonstrations spread 2 m): directions alone favour goal 1; with
    /// the speed factor, goal 0's fading field explains the rest and wins. The factor's cost
    /// is the log-normal's exponent.
    #[test]
    fn speed_evidence_sees_a_hand_at_rest_arriving_at_its_goal() {
        let gmr = narrow(2.0);
        let goals = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(-0.2, 0.0, 0.0)];
        let obs: Vec<(DVec3, DVec3)> = (0..10)
            .map(|_| (DVec3::new(-0.008, 0.0, 0.0), DVec3::new(-0.005, 0.0, 0.0)))
            .collect();
        let mut cfg = product(10);
        cfg.likelihood.speed_spread = None;
        let directions_only = run(&cfg, gmr.clone(), &goals, &obs);
        cfg.likelihood.speed_spread = Some(0.0);
        let zero = run(&cfg, gmr.clone(), &goals, &obs);
        assert_eq!(
            zero.costs, directions_only.costs,
            "a spread of 0 is no speed evidence"
        );
        cfg.likelihood.speed_spread = Some(0.5);
        let with_speed = run(&cfg, gmr.clone(), &goals, &obs);
        assert_eq!(directions_only.best, Some(1), "{directions_only:?}");
        assert_eq!(with_speed.best, Some(0), "{with_speed:?}");
        // Each observation adds (ln(max(s, s₀) / max(m, s₀)))² / 2σ² to goal 1's cost (the
        // hand at s₀, the model 0.192 m/s from goal 1) and nothing to goal 0's (both at s₀).
        let r: f64 = (0.02f64 / 0.192).ln();
        let extra = 10.0 * r * r / (2.0 * 0.25);
        let gap = |p: &Posterior| p.costs[1] - p.costs[0];
        let added = gap(&with_speed) - gap(&directions_only);
        assert!((added - extra).abs() < 1e-6, "{added} vs {extra}");
    }

    /// "None of the goals": a hand approaching goal 0 as its demonstrations did keeps its
    /// confidence; a hand creeping far from both goals, in neither's direction, gets none,
    /// where the goals-only posterior is sure of goal 0.
    #[test]
    fn none_of_the_goals_takes_the_confidence_when_no_goal_explains_the_motion() {
        let gmr = narrow(0.3);
        let goals = [DVec3::new(0.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0)];
        let mut cfg = product(8);
        cfg.likelihood.inside_concentration = Some(12.0);
        cfg.likelihood.speed_spread = Some(0.5);
        cfg.likelihood.none_prior = None;
        let approach: Vec<(DVec3, DVec3)> = (0..8)
            .map(|s| {
                let x = 0.2 - 0.01 * s as f64;
                (DVec3::new(x, 0.0, 0.0), DVec3::new(-x, 0.0, 0.0))
            })
            .collect();
        let creep: Vec<(DVec3, DVec3)> = (0..8)
            .map(|s| {
                let p = DVec3::new(0.35, 0.5 + 0.0005 * s as f64, 0.0);
                (p, DVec3::new(0.0, 0.025, 0.0))
            })
            .collect();
        let goals_only = run(&cfg, gmr.clone(), &goals, &creep);
        cfg.likelihood.none_prior = Some(0.1);
        let arriving = run(&cfg, gmr.clone(), &goals, &approach);
        let creeping = run(&cfg, gmr.clone(), &goals, &creep);
        assert_eq!(arriving.best, Some(0));
        assert!(arriving.confidence > 0.9, "{}", arriving.confidence);
        assert_eq!(goals_only.best, Some(0));
        assert!(goals_only.confidence > 0.5, "{}", goals_only.confidence);
        assert!(creeping.confidence < 0.05, "{}", creeping.confidence);
        // The goals' probabilities are the same with and without "none": it only competes
        // for the confidence.
        assert_eq!(creeping.probabilities, goals_only.probabilities);
    }
}
