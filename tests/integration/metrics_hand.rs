//! The model figures (velocity RMSE, ė, DTWD, the converged fraction of the grid check) and
//! the planner's p_T against values computed by hand on inputs small enough to do so, with
//! one-component models where f̂(ξ) = A ξ exactly (a single Gaussian has weight 1
//! everywhere), through the public API only.

use glam::DVec3;
use shared_intent::assist::{plan, AssistConfig};
use shared_intent::behavior::metrics::{converged_fraction, dtwd, edot, vrmse};
use shared_intent::behavior::{dtw_distance, Component, DemoSet, Demonstration, DtwScratch};
use shared_intent::behavior::{Gmr, SedsParams};

/// f̂(ξ) = A ξ, `a` row-major, 2-D or 3-D.
fn linear(dim: usize, a: &[f64]) -> Gmr {
    let mut sigma = vec![0.0; dim * dim];
    for i in 0..dim {
        sigma[i * dim + i] = 0.05;
    }
    Gmr::new(&SedsParams {
        dim,
        components: vec![Component {
            prior: 1.0,
            mu_x: vec![0.0; dim],
            sigma_x: sigma,
            a: a.to_vec(),
        }],
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

fn demo(
    index: usize,
    period: f64,
    positions: &[[f64; 2]],
    velocities: &[[f64; 2]],
) -> Demonstration {
    let v2 = |p: &[f64; 2]| DVec3::new(p[0], p[1], 0.0);
    Demonstration {
        index,
        times: (0..positions.len()).map(|i| i as f64 * period).collect(),
        positions: positions.iter().map(v2).collect(),
        velocities: velocities.iter().map(v2).collect(),
    }
}

fn set(demos: Vec<Demonstration>) -> DemoSet {
    DemoSet {
        dim: 2,
        demos,
        warnings: vec![],
    }
}

fn near(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// A = diag(−1, −2), four samples:
///
/// | ξ      | ξ̇       | f̂(ξ)      | f̂ − ξ̇    | sqrt(|e|²/2) | ė                 |
/// |--------|---------|-----------|-----------|--------------|-------------------|
/// | (1, 0) | (0, 0)  | (−1, 0)   | (−1, 0)   | √½           | left out (ξ̇ = 0)  |
/// | (0, 1) | (0, −2) | (0, −2)   | 0         | 0            | 0                 |
/// | (1, 1) | (−1, 0) | (−1, −2)  | (0, −2)   | √2           | 1 − 1/√5          |
/// | (0, 0) | (1, 0)  | (0, 0)    | (−1, 0)   | √½           | left out (f̂ = 0)  |
///
/// RMSE = (√½ + 0 + √2 + √½)/4 = √2/2; ė = (0 + 1 − 1/√5)/2.
#[test]
fn velocity_rmse_and_direction_error_by_hand() {
    let gmr = linear(2, &[-1.0, 0.0, 0.0, -2.0]);
    let demos = set(vec![
        demo(
            0,
            0.1,
            &[[1.0, 0.0], [0.0, 1.0]],
            &[[0.0, 0.0], [0.0, -2.0]],
        ),
        demo(
            1,
            0.1,
            &[[1.0, 1.0], [0.0, 0.0]],
            &[[-1.0, 0.0], [1.0, 0.0]],
        ),
    ]);
    let rmse = vrmse(&gmr, &demos);
    assert!(near(rmse, 2f64.sqrt() / 2.0, 1e-12), "vrmse {rmse}");
    let e = edot(&gmr, &demos);
    let hand = (1.0 - 1.0 / 5f64.sqrt()) / 2.0;
    assert!(near(e, hand, 1e-12), "edot {e}, by hand {hand}");
    // A perfect model of the moving samples: both figures vanish.
    let exact = set(vec![demo(
        0,
        0.1,
        &[[0.0, 1.0], [2.0, 0.0]],
        &[[0.0, -2.0], [-2.0, 0.0]],
    )]);
    assert_eq!(vrmse(&gmr, &exact), 0.0);
    assert_eq!(edot(&gmr, &exact), 0.0);
    // Only still samples: no direction anywhere, ė is undefined rather than 0.
    let still = set(vec![demo(0, 0.1, &[[1.0, 0.0]], &[[0.0, 0.0]])]);
    assert!(edot(&gmr, &still).is_nan());
}

/// DTW: [0, 1, 2] against [0, 2] (on the x axis) pairs 0–0, 1–0 or 1–2, 2–2: distance 1.
/// DTWD with A = −I and the Euler step of the demonstration's period 1 s: from x = 1 the
/// rollout steps to 1 − 1·1 = 0 and stops, [1, 0]; against the demonstration [1, 0.5, 0] the
/// warping path costs |0.5 − 1| or |0.5 − 0| = 0.5. A second demonstration, (0, 2) → (0, 0),
/// is reproduced exactly (distance 0): the mean over both is 0.25.
#[test]
fn dtw_and_dtwd_by_hand() {
    let x = |v: f64| DVec3::new(v, 0.0, 0.0);
    let mut scratch = DtwScratch::default();
    let d = dtw_distance(&[x(0.0), x(1.0), x(2.0)], &[x(0.0), x(2.0)], &mut scratch);
    assert_eq!(d, 1.0);
    assert_eq!(
        dtw_distance(&[x(1.0)], &[x(1.0), x(4.0)], &mut scratch),
        3.0
    );

    let gmr = linear(2, &[-1.0, 0.0, 0.0, -1.0]);
    let one = demo(
        0,
        1.0,
        &[[1.0, 0.0], [0.5, 0.0], [0.0, 0.0]],
        &[[-0.5, 0.0], [-0.5, 0.0], [0.0, 0.0]],
    );
    let two = demo(
        1,
        1.0,
        &[[0.0, 2.0], [0.0, 0.0]],
        &[[0.0, -2.0], [0.0, 0.0]],
    );
    assert_eq!(dtwd(&gmr, &set(vec![one.clone()])), 0.5);
    assert_eq!(dtwd(&gmr, &set(vec![two.clone()])), 0.0);
    assert_eq!(dtwd(&gmr, &set(vec![one, two])), 0.25);
}

/// The grid check on one demonstration from (1, 1) to (0, 0), 11 samples 0.1 s apart: the
/// bounding box [0, 1]² enlarged 1.5× about its centre is [−0.25, 1.25]², a 20 × 20 grid of
/// step 1.5/19; the tolerance is 1 % of the box diagonal, 0.01·√2 ≈ 0.01414; the allowed time
/// is factor × max(duration 1 s, 100 periods = 10 s). With f̂ = −λ ξ an Euler rollout
/// shrinks |ξ| by (1 − 0.1 λ) per step, so a start converges iff
/// |ξ₀| (1 − 0.1 λ)^steps ≤ 0.01414. The grid point nearest the origin is (3, 3), at
/// (−0.25 + 3·1.5/19)·√2 ≈ 0.01861 (the next, (3, 4), at ≈ 0.0671):
/// * λ = 2, factor 20 (2000 steps of × 0.8): every one of the 400 starts converges;
/// * λ = 0.1, factor 1 (100 steps of × 0.99, × 0.366 in all): only (3, 3) (0.0068; (3, 4)
///   ends at 0.0246), 1 of 400;
/// * λ = 0.001, factor 1 (× 0.99 in all): none (0.0184 > 0.01414).
#[test]
fn converged_fraction_by_hand() {
    let positions: Vec<[f64; 2]> = (0..11)
        .map(|i| {
            let s = 1.0 - i as f64 / 10.0;
            [s, s]
        })
        .collect();
    let velocities = vec![[-1.0, -1.0]; 11];
    let demos = set(vec![demo(0, 0.1, &positions, &velocities)]);
    let model = |l: f64| linear(2, &[-l, 0.0, 0.0, -l]);

    let all = converged_fraction(&model(2.0), &demos, 20.0);
    assert_eq!((all.starts, all.converged), (400, 400));
    assert_eq!(all.fraction, 1.0);
    assert!(near(all.tolerance, 0.01 * 2f64.sqrt(), 1e-12), "{all:?}");
    assert!(near(all.horizon, 200.0, 1e-9), "{all:?}");

    let one = converged_fraction(&model(0.1), &demos, 1.0);
    assert_eq!((one.starts, one.converged), (400, 1), "{one:?}");
    assert_eq!(one.fraction, 1.0 / 400.0);
    assert!(near(one.horizon, 10.0, 1e-9), "{one:?}");

    let none = converged_fraction(&model(0.001), &demos, 1.0);
    assert_eq!((none.starts, none.converged), (400, 0), "{none:?}");
    assert_eq!(none.fraction, 0.0);
}

/// In 3-D the grid is 6 × 6 × 6.
#[test]
fn converged_fraction_in_3d_uses_a_216_point_grid() {
    let gmr = linear(3, &[-2.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, -2.0]);
    let d = Demonstration {
        index: 0,
        times: (0..11).map(|i| i as f64 * 0.1).collect(),
        positions: (0..11)
            .map(|i| DVec3::splat(1.0 - i as f64 / 10.0))
            .collect(),
        velocities: vec![DVec3::splat(-1.0); 11],
    };
    let demos = DemoSet {
        dim: 3,
        demos: vec![d],
        warnings: vec![],
    };
    let g = converged_fraction(&gmr, &demos, 20.0);
    assert_eq!((g.starts, g.converged, g.fraction), (216, 216, 1.0));
}

/// p_T = f̂(ξ_T − G) (eq. 11) on A = [[−1, 2, 0], [−2, −1, 0], [0, 0, −3]] (A + Aᵀ =
/// diag(−2, −2, −6) ≺ 0, a swirl): at ξ_T − G = (0.05, 0.1, 0.05), A(ξ_T − G) =
/// (−0.05 + 0.2, −0.1 − 0.1, −0.15) = (0.15, −0.2, −0.15), |·| = √0.085 ≈ 0.29 under the
/// 0.5 limit, so p_T is exactly that; at ξ_T − G = (1, 0, 0), A(ξ_T − G) = (−1, −2, 0),
/// |·| = √5 above the limit, so p_T is (−1, −2, 0)·0.5/√5.
#[test]
fn the_planner_is_the_model_velocity_towards_the_goal() {
    let gmr = linear(3, &[-1.0, 2.0, 0.0, -2.0, -1.0, 0.0, 0.0, 0.0, -3.0]);
    let cfg = AssistConfig::default();
    assert_eq!(cfg.speed_limit, 0.5);
    let goal = DVec3::new(0.05, 0.1, 0.0);
    let p = plan(&gmr, DVec3::new(0.1, 0.2, 0.05), goal, &cfg);
    let hand = DVec3::new(0.15, -0.2, -0.15);
    assert!((p - hand).length() < 1e-12, "p_T {p}, by hand {hand}");

    let far = plan(&gmr, goal + DVec3::X, goal, &cfg);
    let hand = DVec3::new(-1.0, -2.0, 0.0) * (0.5 / 5f64.sqrt());
    assert!((far - hand).length() < 1e-9, "p_T {far}, by hand {hand}");
    assert!(far.length() <= cfg.speed_limit, "{}", far.length());

    // At the goal the plan is to stay.
    assert_eq!(plan(&gmr, goal, goal, &cfg), DVec3::ZERO);
    // It moves with the goal: only ξ_T − G matters.
    let shifted = plan(
        &gmr,
        DVec3::new(0.1, 0.2, 0.05) + DVec3::new(3.0, -1.0, 2.0),
        goal + DVec3::new(3.0, -1.0, 2.0),
        &cfg,
    );
    assert!((shifted - DVec3::new(0.15, -0.2, -0.15)).length() < 1e-12);
}
