//! Where an arm stands for a scene: the home pose's hand position and the base's turn, so
//! that every point a trial of the scene can need — each start and the corners of its spread,
//! each goal, the corners of the region unknown targets are drawn from — is in the arm's
//! reach from there.
//!
//! Why a search: one rule (home at the scene's middle, base turned to reach along +y) does
//! not fit every scene. `table-4` spreads its starts 0.66 m wide across the arm's reach, and
//! the near ones fall under its shoulder; `collinear` and `unintended-right` start 0.5 m in
//! front of their goals. A real cell places its robot per task too. The search walks a fixed
//! list of sites in order and takes the first that reaches everything, so a scene the rule
//! already fits keeps it, and the result is the same on every machine. A scene file can name
//! its site instead (`arm_centre`, `arm_yaw`), which is then checked, not searched.

use glam::DVec3;
use shared_intent_core::arm::{arm_for, RobotKind};

use super::scene::{ArmSite, Scene, TargetRule, UNKNOWN_TARGET_REGION};
use super::StudyError;

/// Base turns the search tries, in order: reaching along +y (the scenes lead from their
/// starts to their goals along +y), along +x, along −x, and the diagonals.
const YAWS: [f64; 6] = [
    std::f64::consts::FRAC_PI_2,
    0.0,
    std::f64::consts::PI,
    std::f64::consts::FRAC_PI_4,
    3.0 * std::f64::consts::FRAC_PI_4,
    -std::f64::consts::FRAC_PI_2,
];

/// Shifts of the home hand from the scene's middle the search tries, in order, m: along the
/// arm's reach (`forward`, negative brings the base nearer to the scene) and vertically. The
/// Panda's reach is 0.855 m; its home hand is about 0.5 m out and 0.5 m up from the base.
const SHIFTS: [(f64, f64); 9] = [
    (0.0, 0.0),
    (0.1, 0.0),
    (-0.1, 0.0),
    (0.0, 0.1),
    (0.1, 0.1),
    (0.2, 0.0),
    (0.0, -0.1),
    (0.1, -0.1),
    (0.2, 0.1),
];

/// How far beyond each point the arm must reach, away from the scene's middle, m. Why: the
/// check drives the Rust arm, whose null space steers clear of the joint limits; PyBullet's
/// arm, whose controller does not, stopped 3.7 cm short of a `table-4` goal the Rust arm
/// reached from a site found without a margin. A scene inside the reach by this much is one
/// any Panda controller can work in.
pub const REACH_MARGIN_M: f64 = 0.05;

/// Every point a trial of `scene` can take the hand to: the starts with the corners of their
/// spread, the goals and, for unknown targets, the corners of their region, each moved
/// [`REACH_MARGIN_M`] further from the scene's middle. Farthest from the middle first, where a
/// site fails soonest.
pub fn must_reach(scene: &Scene) -> Vec<DVec3> {
    let (j, jz) = (scene.jitter, scene.jitter * 0.5);
    let sign = |corner: usize, bit: usize| if corner & bit == 0 { -1.0 } else { 1.0 };
    let offsets: Vec<DVec3> = std::iter::once(DVec3::ZERO)
        .chain((0..8).map(|c| DVec3::new(sign(c, 1) * j, sign(c, 2) * j, sign(c, 4) * jz)))
        .collect();
    let mut points: Vec<DVec3> = scene
        .starts
        .iter()
        .flat_map(|s| offsets.iter().map(move |o| *s + *o))
        .chain(scene.goals.iter().copied())
        .collect();
    if let TargetRule::Unknown { .. } = scene.rule {
        let (lo, hi) = UNKNOWN_TARGET_REGION;
        points.extend((0..4).map(|c| {
            DVec3::new(
                if c & 1 == 0 { lo.x } else { hi.x },
                if c & 2 == 0 { lo.y } else { hi.y },
                lo.z,
            )
        }));
    }
    let middle = scene.centre();
    for p in &mut points {
        *p += (*p - middle).normalize_or_zero() * REACH_MARGIN_M;
    }
    points.sort_by(|a, b| b.distance(middle).total_cmp(&a.distance(middle)));
    points.dedup();
    points
}

/// Whether the arm `kind` at `site` reaches every point of `scene` ([`must_reach`]): the
/// first point it cannot reach, with how far short the hand stopped.
pub fn check_site(kind: RobotKind, scene: &Scene, site: &ArmSite) -> Result<(), StudyError> {
    for p in must_reach(scene) {
        arm_for(kind, p.to_array(), Some(site.centre), site.yaw).map_err(|e| {
            StudyError::Invalid(format!(
                "scene {}: arm at centre {:?}, yaw {:.3} rad: {e}",
                scene.name, site.centre, site.yaw
            ))
        })?;
    }
    Ok(())
}

/// The first site of the fixed search order ([`YAWS`] × [`SHIFTS`], the middle-of-scene rule
/// first) from which the arm reaches all of `scene`; an error naming the scene when none does.
pub fn search_site(kind: RobotKind, scene: &Scene) -> Result<ArmSite, StudyError> {
    let middle = scene.centre();
    let mut tried = 0;
    for yaw in YAWS {
        let forward = DVec3::new(yaw.cos(), yaw.sin(), 0.0);
        for (along, up) in SHIFTS {
            let centre = middle + forward * along + DVec3::Z * up;
            let site = ArmSite {
                centre: centre.to_array(),
                yaw,
            };
            tried += 1;
            if check_site(kind, scene, &site).is_ok() {
                return Ok(site);
            }
        }
    }
    Err(StudyError::Invalid(format!(
        "scene {}: no arm site of the {tried} the search tries reaches all its starts and goals; \
         name one in the scene file (arm_centre, arm_yaw)",
        scene.name
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::study::{scene, STUDY_SCENES};

    #[test]
    fn every_study_scene_has_a_site_the_panda_reaches_it_all_from() {
        for name in STUDY_SCENES {
            let s = scene(name).unwrap_or_else(|e| panic!("{e}"));
            let site = search_site(RobotKind::Panda, &s).unwrap_or_else(|e| panic!("{e}"));
            check_site(RobotKind::Panda, &s, &site).unwrap_or_else(|e| panic!("{e}"));
            println!("{name}: {site:?}");
        }
    }

    #[test]
    fn a_scene_the_middle_rule_fits_keeps_it() {
        // Two goals and a start within a hand's breadth of the home pose.
        let mut s = scene("collinear").unwrap_or_else(|e| panic!("{e}"));
        s.goals = vec![DVec3::new(0.0, -0.2, 0.1), DVec3::new(0.05, -0.2, 0.1)];
        s.starts = vec![DVec3::new(0.0, -0.3, 0.1)];
        let site = search_site(RobotKind::Panda, &s).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(site, ArmSite::middle_of(&s));
    }

    #[test]
    fn the_rule_misses_the_wide_scene_and_the_search_does_not() {
        let s = scene("table-4").unwrap_or_else(|e| panic!("{e}"));
        let e = check_site(RobotKind::Panda, &s, &ArmSite::middle_of(&s))
            .expect_err("table-4's near starts are under the shoulder")
            .to_string();
        assert!(
            e.contains("scene table-4") && e.contains("out of reach"),
            "{e}"
        );
        let site = search_site(RobotKind::Panda, &s).unwrap_or_else(|e| panic!("{e}"));
        assert_ne!(site, ArmSite::middle_of(&s));
    }

    #[test]
    fn the_must_reach_set_holds_the_spread_corners_goals_and_unknown_region() {
        let s = scene("unknown-goal").unwrap_or_else(|e| panic!("{e}"));
        let pts = must_reach(&s);
        // 8 starts × (itself + 8 corners) + 2 goals + 4 region corners.
        assert_eq!(pts.len(), 8 * 9 + 2 + 4);
        let middle = s.centre();
        assert!(pts
            .windows(2)
            .all(|w| w[0].distance(middle) >= w[1].distance(middle)));
    }

    #[test]
    fn a_scene_out_of_every_reach_is_refused_by_name() {
        let mut s = scene("collinear").unwrap_or_else(|e| panic!("{e}"));
        s.goals[1] = DVec3::new(0.0, 3.0, 0.05);
        s.name = "far".into();
        let e = search_site(RobotKind::Panda, &s)
            .expect_err("3 m away")
            .to_string();
        assert!(e.contains("scene far"), "{e}");
    }
}
