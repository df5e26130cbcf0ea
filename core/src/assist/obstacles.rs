//! Obstacles the assistance goes around and the robot never enters: spheres in the
//! pipeline's frame, each inflated by a safety margin.
//!
//! Two guards, for two different jobs:
//! - **the plan goes around** ([`Obstacles::modulate`]): the planner's field p_T = f̂(ξ − G*)
//!   is multiplied by Khansari-Zadeh & Billard's modulation matrix (2012, "A dynamical
//!   system approach to realtime obstacle avoidance"), M(ξ) = E D(ξ) Eᵀ with E the
//!   obstacle's normal and tangents and D = diag(1 − ω/Γ, 1 + ω/Γ, 1 + ω/Γ), Γ(ξ) =
//!   (|ξ − c| / R)² the distance function (1 on the inflated surface) and ω the weights of
//!   their paper's eq. 19 for several obstacles. The normal speed vanishes on the surface, so
//!   the plan never enters an obstacle from outside, and the tangential speed grows as it
//!   slows, so it slides round it; for a goal outside every obstacle the modulated flow still
//!   converges to the goal from everywhere outside but a set of measure zero (the saddle point
//!   behind each obstacle). The modulation acts only while the flow approaches the obstacle
//!   (ṅ·f̂ < 0): leaving it, the field is the model's own, which removes the modulation's
//!   "tail effect" (a flow slowed behind an obstacle it has passed), as Huber, Billard &
//!   Slotine (2019) do.
//! - **the robot never enters** ([`Obstacles::fixture`]): a virtual fixture on the executed
//!   command, in the manner of the workspace box (`arm::workspace`). Towards an obstacle, the
//!   command's normal speed is at most `gain` × the distance left to the inflated surface
//!   (none at or inside it); along it and away from it the command is unchanged. So whatever
//!   the operator or the plan asks, the robot slows down into the margin and stops at it.
//!   Why both: the plan is only a part of u* = (1 − α)u + αp; the fixture holds for all of it.
//!
//! Fixed capacity ([`MAX_OBSTACLES`]) so a set is `Copy` and a step allocates nothing.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// Most obstacles a scene may declare.
pub const MAX_OBSTACLES: usize = 16;

/// The margin every sphere is inflated by unless a configuration says otherwise, m: a hand's
/// tremor and an arm's tracking error stay well inside 2 cm.
pub const DEFAULT_MARGIN_M: f64 = 0.02;

/// The fixture's approach gain unless a configuration says otherwise, 1/s: the workspace
/// box's, so at 10 the robot covers at most a tenth of the distance left per 10 ms and a
/// 50 Hz step at most a fifth (it never crosses the surface in one step).
pub const DEFAULT_APPROACH_GAIN: f64 = 10.0;

/// A sphere, metres in the pipeline's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sphere {
    pub center: [f64; 3],
    pub radius: f64,
}

/// Why a set of obstacles was refused, naming the obstacle and its field.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ObstacleError {
    #[error("{count} obstacles, more than the {MAX_OBSTACLES} a scene may hold")]
    TooMany { count: usize },
    #[error("obstacle {index}: {field} = {value} must be finite")]
    NotFinite {
        index: usize,
        field: &'static str,
        value: f64,
    },
    #[error("obstacle {index}: radius = {value} must be positive")]
    Radius { index: usize, value: f64 },
    #[error("obstacle margin = {0} must be finite and not negative (m)")]
    Margin(f64),
    #[error("obstacle approach gain = {0} must be positive and finite (1/s)")]
    Gain(f64),
}

/// The obstacles of a scene, with the margin every one is inflated by.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacles {
    spheres: [Sphere; MAX_OBSTACLES],
    count: usize,
    margin: f64,
    /// Normal speed towards an inflated surface at most this times the distance to it, 1/s.
    gain: f64,
}

impl Default for Obstacles {
    fn default() -> Self {
        Self::none()
    }
}

/// Below this distance from a centre the normal is undefined; the point counts as inside.
const AT_CENTRE: f64 = 1e-12;

impl Obstacles {
    /// No obstacles: both guards leave every velocity as it is.
    pub const fn none() -> Self {
        Self {
            spheres: [Sphere {
                center: [0.0; 3],
                radius: 0.0,
            }; MAX_OBSTACLES],
            count: 0,
            margin: 0.0,
            gain: 1.0,
        }
    }

    /// `spheres`, each inflated by `margin` (m); the fixture's approach `gain` (1/s).
    pub fn new(spheres: &[Sphere], margin: f64, gain: f64) -> Result<Self, ObstacleError> {
        if spheres.len() > MAX_OBSTACLES {
            return Err(ObstacleError::TooMany {
                count: spheres.len(),
            });
        }
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(ObstacleError::Margin(margin));
        }
        if !(gain.is_finite() && gain > 0.0) {
            return Err(ObstacleError::Gain(gain));
        }
        let mut set = Self {
            margin,
            gain,
            ..Self::none()
        };
        for (index, s) in spheres.iter().enumerate() {
            for (k, &c) in s.center.iter().enumerate() {
                if !c.is_finite() {
                    let field = ["center.x", "center.y", "center.z"][k];
                    return Err(ObstacleError::NotFinite {
                        index,
                        field,
                        value: c,
                    });
                }
            }
            if !s.radius.is_finite() {
                return Err(ObstacleError::NotFinite {
                    index,
                    field: "radius",
                    value: s.radius,
                });
            }
            if s.radius <= 0.0 {
                return Err(ObstacleError::Radius {
                    index,
                    value: s.radius,
                });
            }
            set.spheres[index] = *s;
        }
        set.count = spheres.len();
        Ok(set)
    }

    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    pub fn spheres(&self) -> &[Sphere] {
        &self.spheres[..self.count]
    }

    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// Centre and inflated radius of each obstacle.
    fn inflated(&self) -> impl Iterator<Item = (DVec3, f64)> + '_ {
        self.spheres()
            .iter()
            .map(|s| (DVec3::from_array(s.center), s.radius + self.margin))
    }

    /// The index of an obstacle `position` is inside (the sphere itself, not its margin).
    pub fn inside(&self, position: DVec3) -> Option<usize> {
        self.spheres()
            .iter()
            .position(|s| position.distance(DVec3::from_array(s.center)) < s.radius)
    }

    /// The plan's velocity `v` at `position`, modulated around every obstacle (see the
    /// module's docs). Unchanged without obstacles, away from approaching ones, and for a
    /// non-finite input.
    pub fn modulate(&self, position: DVec3, v: DVec3) -> DVec3 {
        if self.count == 0 || !position.is_finite() || !v.is_finite() {
            return v;
        }
        // Γ_k − 1 for the weights; inside an inflated sphere Γ is taken as 1 (on the
        // surface: no normal speed inwards), so the flow slides out along the tangent.
        let mut excess = [0.0; MAX_OBSTACLES];
        for (k, (c, r)) in self.inflated().enumerate() {
            excess[k] = ((position.distance_squared(c) / (r * r)) - 1.0).max(0.0);
        }
        let mut out = v;
        for (k, (c, _)) in self.inflated().enumerate() {
            let offset = position - c;
            let d = offset.length();
            if d < AT_CENTRE {
                continue;
            }
            let n = offset / d;
            if n.dot(out) >= 0.0 {
                continue; // leaving or passing it: no tail effect
            }
            // Eq. 19: ω_k = Π_{i≠k} (Γ_i − 1) / ((Γ_k − 1) + (Γ_i − 1)); 1 alone.
            let mut weight = 1.0;
            for i in (0..self.count).filter(|&i| i != k) {
                let sum = excess[k] + excess[i];
                weight *= if sum > 0.0 { excess[i] / sum } else { 0.5 };
            }
            let gamma = excess[k] + 1.0;
            let (normal, tangent) = (1.0 - weight / gamma, 1.0 + weight / gamma);
            // E D Eᵀ v for an orthonormal E = [n, t₁, t₂]: λ_t v + (λ_n − λ_t)(n·v) n.
            out = tangent * out + (normal - tangent) * n.dot(out) * n;
        }
        out
    }

    /// The executed command `v` at `position` under the fixture (see the module's docs),
    /// and the index of the first obstacle that held it back, if one did.
    pub fn fixture(&self, position: DVec3, v: DVec3) -> (DVec3, Option<usize>) {
        let mut out = v;
        let mut first = None;
        if !position.is_finite() || !v.is_finite() {
            return (v, None);
        }
        for (k, (c, r)) in self.inflated().enumerate() {
            let offset = position - c;
            let d = offset.length();
            let n = if d < AT_CENTRE { DVec3::Z } else { offset / d };
            let inwards = -n.dot(out);
            let allowed = (d - r).max(0.0) * self.gain;
            if inwards > allowed {
                out += (inwards - allowed) * n;
                first.get_or_insert(k);
            }
        }
        (out, first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(center: [f64; 3], radius: f64) -> Obstacles {
        Obstacles::new(&[Sphere { center, radius }], 0.02, 10.0).expect("valid")
    }

    /// A stable linear field towards `goal`, the shape of every learned f̂ near its goal.
    fn field(x: DVec3, goal: DVec3) -> DVec3 {
        (goal - x) * 2.0
    }

    #[test]
    fn without_obstacles_nothing_changes() {
        let o = Obstacles::none();
        let v = DVec3::new(0.3, -0.2, 0.1);
        assert_eq!(o.modulate(DVec3::ZERO, v), v);
        assert_eq!(o.fixture(DVec3::ZERO, v), (v, None));
    }

    #[test]
    fn the_modulated_plan_goes_round_and_still_reaches_the_goal() {
        // A sphere right on the straight line from each start to the goal.
        let o = one([0.0, 0.0, 0.1], 0.08);
        let goal = DVec3::new(0.0, 0.3, 0.1);
        let inflated = 0.08 + 0.02;
        for start in [
            DVec3::new(0.01, -0.3, 0.1),
            DVec3::new(-0.05, -0.25, 0.12),
            DVec3::new(0.0, -0.3, 0.14),
        ] {
            let mut x = start;
            let mut closest = f64::INFINITY;
            for _ in 0..4000 {
                let v = o.modulate(x, field(x, goal));
                x += v * 0.002;
                closest = closest.min(x.distance(DVec3::new(0.0, 0.0, 0.1)));
            }
            assert!(closest > inflated - 0.005, "{start}: came within {closest}");
            assert!(x.distance(goal) < 1e-3, "{start}: ended at {x}");
        }
    }

    #[test]
    fn between_two_obstacles_no_start_enters_either_and_every_one_arrives() {
        let spheres = [
            Sphere {
                center: [-0.06, 0.0, 0.1],
                radius: 0.05,
            },
            Sphere {
                center: [0.09, 0.05, 0.1],
                radius: 0.06,
            },
        ];
        let o = Obstacles::new(&spheres, 0.01, 10.0).expect("valid");
        let goal = DVec3::new(0.01, 0.3, 0.1);
        for i in 0..7 {
            for j in 0..3 {
                // Off every line of symmetry, so no start sits on a saddle's measure-zero set.
                let start = DVec3::new(-0.2 + 0.0613 * i as f64, -0.3, 0.05 + 0.0437 * j as f64);
                let mut x = start;
                for _ in 0..6000 {
                    x += o.modulate(x, field(x, goal)) * 0.002;
                    for (c, r) in o.inflated() {
                        assert!(x.distance(c) > r - 0.005, "{start}: entered at {x}");
                    }
                }
                assert!(x.distance(goal) < 1e-3, "{start}: ended at {x}");
            }
        }
    }

    #[test]
    fn a_flow_leaving_an_obstacle_is_the_models_own() {
        let o = one([0.0, 0.0, 0.0], 0.1);
        let x = DVec3::new(0.0, 0.15, 0.0);
        let away = DVec3::new(0.1, 0.2, 0.0);
        assert_eq!(o.modulate(x, away), away);
        // Approaching head-on on the inflated surface: no normal speed is left.
        let on = DVec3::new(0.0, 0.12, 0.0);
        let v = o.modulate(on, DVec3::new(0.05, -0.2, 0.0));
        assert!(v.y.abs() < 1e-12, "{v}");
    }

    #[test]
    fn the_fixture_stops_a_command_at_the_margin_and_lets_it_slide_and_leave() {
        let o = one([0.0, 0.0, 0.0], 0.1);
        let mut x = DVec3::new(0.0, 0.4, 0.0);
        let mut held = 0;
        for _ in 0..2000 {
            let (v, hit) = o.fixture(x, DVec3::new(0.05, -0.5, 0.0));
            held += usize::from(hit.is_some());
            x += v * 0.002;
            assert!(x.length() >= 0.12 - 1e-9, "entered the margin at {x}");
        }
        assert!(held > 0);
        assert!(x.x > 0.05, "it slid along the surface: {x}");
        let (v, hit) = o.fixture(x, DVec3::new(0.0, 0.3, 0.0));
        assert_eq!(
            (v, hit),
            (DVec3::new(0.0, 0.3, 0.0), None),
            "leaving is free"
        );
    }

    #[test]
    fn bad_obstacles_are_refused_by_field() {
        let s = |center, radius| Sphere { center, radius };
        let e = Obstacles::new(&[s([0.0; 3], 0.1), s([f64::NAN, 0.0, 0.0], 0.1)], 0.0, 1.0)
            .unwrap_err()
            .to_string();
        assert_eq!(e, "obstacle 1: center.x = NaN must be finite");
        let e = Obstacles::new(&[s([0.0; 3], -0.1)], 0.0, 1.0).unwrap_err();
        assert_eq!(
            e,
            ObstacleError::Radius {
                index: 0,
                value: -0.1
            }
        );
        let many = vec![s([0.0; 3], 0.1); MAX_OBSTACLES + 1];
        assert!(matches!(
            Obstacles::new(&many, 0.0, 1.0),
            Err(ObstacleError::TooMany { count: 17 })
        ));
        assert_eq!(
            Obstacles::new(&[], -1.0, 1.0),
            Err(ObstacleError::Margin(-1.0))
        );
    }
}
