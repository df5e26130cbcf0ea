//! Learning end to end on demonstrations generated here: 3-D motions from a known stable
//! system, the likelihood objective, determinism, and K too large for the data.

use glam::DVec3;
use shared_intent::behavior::{
    dtw_distance, learn, BehaviorError, ComponentChoice, DemoSet, Demonstration, DtwScratch,
    LearnOptions, Objective, RolloutOptions,
};

/// A nonlinear 3-D motion converging to the origin: a spiral in x-y whose rotation slows as
/// it approaches, with z decaying at its own rate.
fn velocity(p: DVec3) -> DVec3 {
    let r = (p.x * p.x + p.y * p.y).sqrt();
    let w = 1.0 + 0.02 * r;
    DVec3::new(-0.8 * p.x - w * p.y, w * p.x - 0.8 * p.y, -1.2 * p.z)
}

fn demos_3d(starts: &[DVec3], samples: usize, dt: f64) -> DemoSet {
    let demos = starts
        .iter()
        .enumerate()
        .map(|(index, &s)| {
            let mut p = s;
            let mut d = Demonstration {
                index,
                times: Vec::new(),
                positions: Vec::new(),
                velocities: Vec::new(),
            };
            for i in 0..samples {
                let v = velocity(p);
                d.times.push(i as f64 * dt);
                d.positions.push(p);
                d.velocities.push(v);
                p += v * dt;
            }
            d
        })
        .collect();
    DemoSet {
        dim: 3,
        demos,
        warnings: Vec::new(),
    }
}

fn starts() -> Vec<DVec3> {
    vec![
        DVec3::new(40.0, 0.0, 20.0),
        DVec3::new(38.0, 6.0, 24.0),
        DVec3::new(42.0, -5.0, 17.0),
    ]
}

#[test]
fn learns_a_stable_3d_model_that_reproduces_the_demonstrations() {
    let set = demos_3d(&starts(), 400, 0.01);
    let opts = LearnOptions {
        components: ComponentChoice::Auto { max: 6 },
        max_iterations: 300,
        ..LearnOptions::default()
    };
    let model = learn(&set, &opts, &mut |_| {}).unwrap();
    assert_eq!(model.dim(), 3);
    assert!(model.params.max_sym_eig() < 0.0);
    let mean_speed: f64 = set
        .demos
        .iter()
        .flat_map(|d| d.velocities.iter().map(|v| v.length()))
        .sum::<f64>()
        / set.samples() as f64;
    let t = &model.training;
    assert!(
        t.train_vrmse < 0.1 * mean_speed,
        "train vRMSE {} vs mean speed {mean_speed}",
        t.train_vrmse
    );
    // The training direction error is recorded and reaches the evaluator.
    let edot = t.train_edot.unwrap_or(f64::NAN);
    assert!((0.0..0.05).contains(&edot), "train ė {edot}");
    assert_eq!(model.gmr().train_edot(), Some(edot));
    // Rollouts from the demonstrations' starts follow them to the target.
    let mut scratch = DtwScratch::default();
    for d in &set.demos {
        let r = model.gmr().rollout(
            d.positions[0],
            DVec3::ZERO,
            &RolloutOptions {
                dt: 0.01,
                tolerance: 0.5,
                max_steps: 5000,
            },
        );
        assert!(r.converged, "demo {} did not converge", d.index);
        let dist = dtw_distance(&d.positions, &r.points, &mut scratch);
        let per_point = dist / d.len().max(r.points.len()) as f64;
        assert!(
            per_point < 1.5,
            "demo {}: mean DTW distance per point {per_point}",
            d.index
        );
    }
}

#[test]
fn likelihood_objective_learns_a_stable_model_too() {
    let set = demos_3d(&starts(), 200, 0.02);
    let opts = LearnOptions {
        components: ComponentChoice::Fixed(3),
        objective: Objective::Likelihood,
        max_iterations: 200,
        ..LearnOptions::default()
    };
    let model = learn(&set, &opts, &mut |_| {}).unwrap();
    assert!(model.params.max_sym_eig() < 0.0);
    assert_eq!(model.training.objective, "likelihood");
    // The likelihood fit is looser than the MSE fit but must still point the right way.
    let mut cos = 0.0;
    let mut n = 0.0;
    for d in &set.demos {
        for (p, v) in d.positions.iter().zip(&d.velocities) {
            let f = model.gmr().velocity(*p);
            cos += f.dot(*v) / (f.length() * v.length()).max(1e-12);
            n += 1.0;
        }
    }
    assert!(cos / n > 0.9, "mean cosine {}", cos / n);
}

#[test]
fn same_seed_same_model_and_progress_is_reported() {
    let set = demos_3d(&starts(), 100, 0.04);
    let opts = LearnOptions {
        components: ComponentChoice::Auto { max: 3 },
        max_iterations: 50,
        seed: 7,
        ..LearnOptions::default()
    };
    let mut reports = 0;
    let a = learn(&set, &opts, &mut |_| reports += 1).unwrap();
    let b = learn(&set, &opts, &mut |_| {}).unwrap();
    assert_eq!(a.params, b.params);
    assert!(reports > 3);
    assert_eq!(a.training.bic.len(), 3);
}

#[test]
fn k_larger_than_the_data_supports_is_an_error() {
    let set = demos_3d(&starts()[..1], 12, 0.1);
    let opts = LearnOptions {
        components: ComponentChoice::Fixed(8),
        ..LearnOptions::default()
    };
    let e = learn(&set, &opts, &mut |_| {}).unwrap_err();
    assert!(
        matches!(
            e,
            BehaviorError::TooManyComponents {
                components: 8,
                samples: 12,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("use fewer components"), "{e}");
    let opts = LearnOptions {
        components: ComponentChoice::Fixed(40),
        ..LearnOptions::default()
    };
    assert!(learn(&set, &opts, &mut |_| {}).is_err());
}
