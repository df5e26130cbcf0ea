//! Property tests of the planner round obstacles (issue 30): over random spheres, goals and
//! starts, the learned model's field modulated by [`Obstacles::modulate`] never takes a
//! start outside an obstacle into it and still arrives at the goal. The field is the
//! crate's shipped model f̂(ξ − G) (`DEFAULT_MODEL_JSON`), bounded by the speed limit, as
//! `infer` plans with it ([`plan_around`]).
//!
//! Excluded, as the modulation's theory excludes them: starts within a millimetre of the
//! line from the goal through a sphere's centre, on the far side (the saddle's set of
//! measure zero, where the flow meets the surface head-on and has no tangent to slide
//! along), and goals inside an inflated sphere (no field can arrive there from outside).

use std::path::Path;

use glam::DVec3;
use proptest::prelude::*;
use shared_intent_core::assist::{plan_around, AssistConfig, Obstacles, Sphere};
use shared_intent_core::behavior::{Gmr, Model};

const MARGIN: f64 = 0.02;
const DT: f64 = 0.002;
/// Integration time, s: the shipped model crosses its 40 cm scene in about 3 s.
const HORIZON_S: f64 = 20.0;
/// How deep a forward-Euler step may graze the inflated surface (the continuous flow has
/// no normal speed on it), m; the sphere itself lies a whole margin further in.
const GRAZE: f64 = 1e-3;

fn model() -> Gmr {
    Model::from_json(
        shared_intent_core::DEFAULT_MODEL_JSON,
        Path::new("model.json"),
    )
    .expect("the shipped model loads")
    .gmr()
    .clone()
}

fn v(a: [f64; 3]) -> DVec3 {
    DVec3::from_array(a)
}

/// Distance from `x` to the half-line from `goal` through `centre`, beyond `centre`.
fn from_saddle_line(x: DVec3, goal: DVec3, centre: DVec3) -> f64 {
    let dir = (centre - goal).normalize();
    let along = (x - centre).dot(dir);
    if along <= 0.0 {
        return f64::INFINITY;
    }
    (x - centre - dir * along).length()
}

/// Integrates the modulated plan from `start`; the closest any point came to each sphere's
/// inflated surface (negative: inside) and the end point.
fn integrate(gmr: &Gmr, obstacles: &Obstacles, start: DVec3, goal: DVec3) -> (f64, DVec3) {
    let cfg = AssistConfig::default();
    let mut x = start;
    let mut closest = f64::INFINITY;
    for _ in 0..(HORIZON_S / DT) as usize {
        x += plan_around(gmr, x, goal, &cfg, obstacles) * DT;
        for s in obstacles.spheres() {
            closest = closest.min(x.distance(v(s.center)) - s.radius - MARGIN);
        }
        if x.distance(goal) < 1e-4 {
            break;
        }
    }
    (closest, x)
}

fn position(lo: f64, hi: f64) -> impl Strategy<Value = [f64; 3]> {
    [lo..hi, lo..hi, lo..hi]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// One sphere somewhere between a start and a goal of the model's 40 cm workspace.
    #[test]
    fn one_sphere_is_never_entered_and_the_goal_is_reached(
        goal in position(-0.2, 0.2),
        start in position(-0.2, 0.2),
        mix in 0.2f64..0.8,
        offset in position(-0.05, 0.05),
        radius in 0.02f64..0.08,
    ) {
        let (goal, start) = (v(goal), v(start));
        let centre = start.lerp(goal, mix) + v(offset);
        let reach = radius + MARGIN;
        prop_assume!(goal.distance(centre) > reach + 0.01);
        prop_assume!(start.distance(centre) > reach + 0.01);
        prop_assume!(from_saddle_line(start, goal, centre) > 1e-3);
        let obstacles = Obstacles::new(
            &[Sphere { center: centre.to_array(), radius }],
            MARGIN,
            10.0,
        )
        .expect("valid");
        let (closest, end) = integrate(&model(), &obstacles, start, goal);
        prop_assert!(closest > -GRAZE, "entered the margin by {:.4} m", -closest);
        prop_assert!(end.distance(goal) < 1e-3, "ended {:.4} m from the goal", end.distance(goal));
    }

    /// Two disjoint spheres, both near the straight line: neither is entered, the goal is
    /// reached.
    #[test]
    fn two_spheres_are_never_entered_and_the_goal_is_reached(
        goal in position(-0.2, 0.2),
        start in position(-0.2, 0.2),
        mixes in (0.2f64..0.45, 0.55f64..0.8),
        offsets in (position(-0.04, 0.04), position(-0.04, 0.04)),
        radii in (0.02f64..0.05, 0.02f64..0.05),
    ) {
        let (goal, start) = (v(goal), v(start));
        let spheres = [
            Sphere { center: (start.lerp(goal, mixes.0) + v(offsets.0)).to_array(), radius: radii.0 },
            Sphere { center: (start.lerp(goal, mixes.1) + v(offsets.1)).to_array(), radius: radii.1 },
        ];
        let (c0, c1) = (v(spheres[0].center), v(spheres[1].center));
        // Disjoint with room to pass between them.
        prop_assume!(c0.distance(c1) > radii.0 + radii.1 + 2.0 * MARGIN + 0.01);
        for s in &spheres {
            let (c, reach) = (v(s.center), s.radius + MARGIN);
            prop_assume!(goal.distance(c) > reach + 0.01);
            prop_assume!(start.distance(c) > reach + 0.01);
            prop_assume!(from_saddle_line(start, goal, c) > 1e-3);
        }
        let obstacles = Obstacles::new(&spheres, MARGIN, 10.0).expect("valid");
        let (closest, end) = integrate(&model(), &obstacles, start, goal);
        prop_assert!(closest > -GRAZE, "entered a margin by {:.4} m", -closest);
        prop_assert!(end.distance(goal) < 1e-3, "ended {:.4} m from the goal", end.distance(goal));
    }
}

/// A reach that follows the field round a ball on its way to goal 0: the predictors told of
/// the ball score it as the model's own motion (SDD and SPD exactly, cost 0), and better
/// than the same predictors blind to the ball.
#[test]
fn predictors_told_of_an_obstacle_score_a_reach_round_it_as_the_models_own() {
    use shared_intent_core::intent::{
        build_predictor, Method, Observation, Posterior, PredictorConfig, Window,
    };
    use std::sync::Arc;

    let gmr = Arc::new(model());
    let goals = [DVec3::new(0.0, 0.1, 0.05), DVec3::new(0.25, 0.05, 0.05)];
    let ball = Sphere {
        center: [0.005, -0.1, 0.05],
        radius: 0.05,
    };
    let obstacles = Obstacles::new(&[ball], MARGIN, 10.0).expect("valid");
    let dt = 0.02;
    let mut x = DVec3::new(0.0, -0.3, 0.05);
    let mut path = Vec::new();
    for _ in 0..30 {
        let v = obstacles.modulate(x, gmr.velocity_towards(x, goals[0]));
        path.push((x, v));
        x += v * dt;
    }
    // The reach did go round the ball (the modulation acted).
    let bent = path
        .iter()
        .any(|(p, v)| (*v - gmr.velocity_towards(*p, goals[0])).length() > 1e-3);
    assert!(bent, "the path never met the ball");
    let cfg = PredictorConfig {
        window: 12,
        ..Default::default()
    };
    for method in [Method::Sdd, Method::Spd, Method::Likelihood] {
        let cost = |told: bool| {
            let mut p = build_predictor(method, &cfg, gmr.clone());
            p.set_goals(&goals);
            if told {
                p.set_obstacles(&obstacles);
            }
            let mut w = Window::new(cfg.window);
            let mut out = Posterior::default();
            let mut worst_gap = f64::NEG_INFINITY;
            for (seq, (position, velocity)) in path.iter().enumerate() {
                w.push(Observation {
                    seq: seq as u64,
                    time: seq as f64 * dt,
                    position: *position,
                    velocity: *velocity,
                });
                p.step(&w, &mut out);
                worst_gap = worst_gap.max(out.costs[0]);
            }
            (worst_gap, out.probabilities[0])
        };
        let (told, p_told) = cost(true);
        let (blind, p_blind) = cost(false);
        assert!(told < blind, "{method:?}: cost {told} told, {blind} blind");
        assert!(
            p_told >= p_blind - 1e-12,
            "{method:?}: P {p_told} told, {p_blind} blind"
        );
        if method != Method::Likelihood {
            assert!(
                told < 1e-9,
                "{method:?}: the model's own motion cost {told}"
            );
        }
    }
}
