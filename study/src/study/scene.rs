//! The study's scenes — the goal set the assistance knows, where trials start, what the
//! operator wants — built in by name or read from a TOML file, and the trials drawn from
//! them, fixed before any condition runs them.
//!
//! A scene file:
//! ```toml
//! goals = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]]   # metres, 2 to MAX_GOALS of them
//! start = [0.1, -0.4, 0.02]
//! start_spread_m = 0.02                        # each trial's start: ± this per axis (z: half)
//! goal = 1                                     # the true goal's index
//! changes = [{ t_s = 0.8, goal = 0 }]          # optional changes of mind
//! arm_centre = [0.0, -0.2, 0.1]                # optional, --robot panda: the home hand
//! arm_yaw = 1.5708                             # and the base's turn (else searched)
//! obstacles = [{ center = [0.1, -0.2, 0.06], radius = 0.04 }]   # optional spheres, m
//! obstacle_margin_m = 0.02                     # optional: each is inflated by this
//! ```

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::StudyError;
use crate::assist::{Obstacles, Sphere, DEFAULT_APPROACH_GAIN, DEFAULT_MARGIN_M};
use crate::intent::MAX_GOALS;

/// The built-in scenes, in report order.
pub const STUDY_SCENES: [&str; 5] = [
    "two-bins",
    "collinear",
    "unintended-right",
    "table-4",
    "unknown-goal",
];

/// The scenes the default arbitration was chosen on (with the `novice` operator); the rest,
/// and the other profiles, are held out.
pub const TRAINING_SCENES: [&str; 3] = ["two-bins", "collinear", "unintended-right"];

/// Goal-rich scenes (issue 27), built in but not in the study's default list: a table of
/// objects as a grid at 10 to 5 cm spacing, a three-shelf rack, and objects strewn at random
/// at least 5 cm apart. `grid-N` holds N goals.
pub const CLUTTER_SCENES: [&str; 7] = [
    "grid-8",
    "grid-16",
    "grid-32",
    "grid-64",
    "grid-128",
    "shelf-32",
    "random-32",
];

/// Scenes with obstacles (issue 30), built in but not in the study's default list: each is
/// the scene its name begins with plus spheres across the operator's way, and draws the
/// same trials as that scene ([`Scene::trials_of`]), so the two compare trial by trial.
pub const OBSTACLE_SCENES: [&str; 3] = [
    "collinear-obstacle",
    "two-bins-obstacle",
    "table-4-obstacle",
];

/// How a scene picks a trial's target.
#[derive(Debug, Clone, PartialEq)]
pub enum TargetRule {
    /// Always this goal of the set, with these changes of mind (step, goal).
    Fixed {
        goal: usize,
        changes: Vec<(usize, usize)>,
    },
    /// Uniformly among the goals; the operator may change its mind to another one.
    Random,
    /// A point outside the goal set, at least this far from every goal.
    Unknown { clearance: f64 },
}

/// A scene of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    pub name: String,
    pub goals: Vec<DVec3>,
    pub starts: Vec<DVec3>,
    /// Each trial's start is a start ± this per axis (half of it vertically), m.
    pub jitter: f64,
    pub rule: TargetRule,
    /// Whether the scene has a known true goal (the figures averaged over "known-goal
    /// scenes" are over these).
    pub known_goal: bool,
    /// Where an arm stands for it (`--robot panda`): named by the scene file, or found by
    /// [`super::placement::search_site`] (`StudyOptions::place_arms`); `None` until then.
    pub arm: Option<ArmSite>,
    /// What the robot must not enter: the plan goes round them and (`StudyOptions::fixture`)
    /// the robot's command is held out of their margin, as the pipeline does with
    /// `[obstacles]`; the operator steers round them too.
    pub obstacles: Obstacles,
    /// The scene whose trials this one draws (its own name, or for an obstacle scene the
    /// scene without the obstacles).
    pub trials_of: String,
}

/// The box unknown targets are drawn from (`TargetRule::Unknown`), min and max corners, m; z
/// is fixed at the lower corner's.
pub const UNKNOWN_TARGET_REGION: (DVec3, DVec3) =
    (DVec3::new(-0.35, -0.2, 0.1), DVec3::new(0.35, 0.1, 0.1));

fn v(x: f64, y: f64, z: f64) -> DVec3 {
    DVec3::new(x, y, z)
}

/// The scene-file form.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    goals: Vec<[f64; 3]>,
    start: [f64; 3],
    #[serde(default)]
    start_spread_m: f64,
    goal: usize,
    #[serde(default)]
    changes: Vec<ChangeFile>,
    #[serde(default)]
    arm_centre: Option<[f64; 3]>,
    #[serde(default)]
    arm_yaw: Option<f64>,
    #[serde(default)]
    obstacles: Vec<Sphere>,
    #[serde(default)]
    obstacle_margin_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ChangeFile {
    t_s: f64,
    goal: usize,
}

impl Scene {
    /// The middle of the scene (its goals and start positions): where an arm's home pose
    /// goes, so that the scene lies in its reach.
    pub fn centre(&self) -> DVec3 {
        let n = (self.goals.len() + self.starts.len()).max(1) as f64;
        (self.goals.iter().sum::<DVec3>() + self.starts.iter().sum::<DVec3>()) / n
    }

    /// One of [`STUDY_SCENES`], [`CLUTTER_SCENES`] or [`OBSTACLE_SCENES`], or a scene file.
    pub fn load(name_or_path: &str, rate_hz: f64) -> Result<Self, StudyError> {
        if STUDY_SCENES.contains(&name_or_path)
            || CLUTTER_SCENES.contains(&name_or_path)
            || OBSTACLE_SCENES.contains(&name_or_path)
        {
            return scene(name_or_path);
        }
        let path = std::path::Path::new(name_or_path);
        if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
            return Err(StudyError::UnknownScene(name_or_path.to_string()));
        }
        let text = std::fs::read_to_string(path).map_err(|e| StudyError::SceneFile {
            file: path.display().to_string(),
            reason: format!("cannot read it: {e}"),
        })?;
        let name = path
            .file_stem()
            .map_or_else(|| "scene".into(), |s| s.to_string_lossy().into_owned());
        Self::from_toml(&text, &name, &path.display().to_string(), rate_hz)
    }

    /// Parses a scene file's text (`origin` names it in errors); change times become steps
    /// at `rate_hz`.
    pub fn from_toml(
        text: &str,
        name: &str,
        origin: &str,
        rate_hz: f64,
    ) -> Result<Self, StudyError> {
        let fail = |reason: String| StudyError::SceneFile {
            file: origin.to_string(),
            reason,
        };
        let de = toml::Deserializer::new(text);
        let f: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            fail(format!("at {path}: {}", e.into_inner().message().trim()))
        })?;
        if !(2..=MAX_GOALS).contains(&f.goals.len()) {
            return Err(fail(format!(
                "goals: {} goals; a scene holds 2 to {MAX_GOALS}",
                f.goals.len()
            )));
        }
        let finite = |p: &[f64; 3]| p.iter().all(|c| c.is_finite() && c.abs() <= 100.0);
        if let Some(i) = f.goals.iter().position(|g| !finite(g)) {
            return Err(fail(format!(
                "goals[{i}]: {:?} is not a finite position within 100 m",
                f.goals[i]
            )));
        }
        if !finite(&f.start) {
            return Err(fail(format!(
                "start: {:?} is not a finite position",
                f.start
            )));
        }
        if !(f.start_spread_m.is_finite() && (0.0..=1.0).contains(&f.start_spread_m)) {
            return Err(fail(format!(
                "start_spread_m: must be in [0, 1] m, got {}",
                f.start_spread_m
            )));
        }
        let n = f.goals.len();
        if f.goal >= n {
            return Err(fail(format!(
                "goal: index {} but the scene has {n} goals (0 to {})",
                f.goal,
                n - 1
            )));
        }
        let mut changes = Vec::new();
        let mut last = 0.0;
        for (i, c) in f.changes.iter().enumerate() {
            if !(c.t_s.is_finite() && c.t_s > last) {
                return Err(fail(format!(
                    "changes[{i}].t_s: {} must be positive and later than the change before",
                    c.t_s
                )));
            }
            if c.goal >= n {
                return Err(fail(format!(
                    "changes[{i}].goal: index {} but the scene has {n} goals",
                    c.goal
                )));
            }
            last = c.t_s;
            changes.push(((c.t_s * rate_hz).round() as usize, c.goal));
        }
        let arm = match (f.arm_centre, f.arm_yaw) {
            (None, None) => None,
            (Some(centre), yaw) => {
                if !finite(&centre) {
                    return Err(fail(format!(
                        "arm_centre: {centre:?} is not a finite position"
                    )));
                }
                let yaw = yaw.unwrap_or(shared_intent_core::arm::DEFAULT_ARM_YAW);
                if !yaw.is_finite() {
                    return Err(fail(format!("arm_yaw: {yaw} is not finite")));
                }
                Some(ArmSite { centre, yaw })
            }
            (None, Some(_)) => {
                return Err(fail(
                    "arm_yaw: needs arm_centre (where the home pose puts the hand)".into(),
                ))
            }
        };
        let margin = f.obstacle_margin_m.unwrap_or(DEFAULT_MARGIN_M);
        let obstacles = Obstacles::new(&f.obstacles, margin, DEFAULT_APPROACH_GAIN)
            .map_err(|e| fail(format!("obstacles: {e}")))?;
        let scene = Self {
            name: name.to_string(),
            goals: f.goals.iter().map(|g| DVec3::from_array(*g)).collect(),
            starts: vec![DVec3::from_array(f.start)],
            jitter: f.start_spread_m,
            rule: TargetRule::Fixed {
                goal: f.goal,
                changes,
            },
            known_goal: true,
            arm,
            obstacles,
            trials_of: name.to_string(),
        };
        scene.check_obstacles().map_err(fail)?;
        Ok(scene)
    }
}

impl Scene {
    /// Refuses a goal or a start (with its spread) inside an obstacle's margin, naming both:
    /// the robot could not reach the one nor leave the other.
    pub fn check_obstacles(&self) -> Result<(), String> {
        let margin = self.obstacles.margin();
        for (k, o) in self.obstacles.spheres().iter().enumerate() {
            let (c, reach) = (DVec3::from_array(o.center), o.radius + margin);
            if let Some(i) = self.goals.iter().position(|g| g.distance(c) <= reach) {
                return Err(format!(
                    "goals[{i}] lies within obstacle {k}'s radius and margin ({reach} m of {:?})",
                    o.center
                ));
            }
            let spread = self.jitter * 1.5;
            if let Some(i) = self
                .starts
                .iter()
                .position(|p| p.distance(c) <= reach + spread)
            {
                return Err(format!(
                    "start {i} (± its spread) lies within obstacle {k}'s radius and margin \
                     ({reach} m of {:?})",
                    o.center
                ));
            }
        }
        Ok(())
    }
}

/// The scene `base` with spheres across the way, named `name`, drawing `base`'s trials.
fn with_obstacles(name: &str, base: &str, spheres: &[Sphere]) -> Result<Scene, StudyError> {
    let mut s = scene(base)?;
    s.name = name.to_string();
    s.obstacles = Obstacles::new(spheres, DEFAULT_MARGIN_M, DEFAULT_APPROACH_GAIN)
        .map_err(|e| StudyError::Invalid(format!("scene {name}: {e}")))?;
    s.check_obstacles()
        .map_err(|e| StudyError::Invalid(format!("scene {name}: {e}")))?;
    Ok(s)
}

/// One of [`STUDY_SCENES`]. The first three are the paper's scenes (as `scenario` builds
/// them), `table-4` is the pipeline's 4-goal scene, `unknown-goal` the two bins with the
/// operator heading elsewhere on the table.
pub fn scene(name: &str) -> Result<Scene, StudyError> {
    let cubes: Vec<DVec3> = [0.05, 0.15, 0.25, 0.35]
        .iter()
        .flat_map(|&x| [v(x, -0.45, 0.02), v(x, -0.3, 0.02)])
        .collect();
    let bins = vec![v(0.2, 0.0, 0.1), v(-0.2, 0.0, 0.1)];
    let fixed = |goal| TargetRule::Fixed {
        goal,
        changes: Vec::new(),
    };
    let s = |goals, starts, jitter, rule| Scene {
        name: name.to_string(),
        goals,
        starts,
        jitter,
        known_goal: !matches!(rule, TargetRule::Unknown { .. }),
        rule,
        arm: None,
        obstacles: Obstacles::none(),
        trials_of: name.to_string(),
    };
    let ball = |center: [f64; 3], radius: f64| Sphere { center, radius };
    Ok(match name {
        "two-bins" => s(bins, cubes, 0.02, TargetRule::Random),
        "collinear" => s(
            vec![v(0.0, -0.15, 0.05), v(0.0, 0.3, 0.05)],
            vec![v(0.0, -0.55, 0.05)],
            0.01,
            fixed(0),
        ),
        "unintended-right" => s(
            vec![v(0.0, 0.0, 0.05), v(0.3, -0.05, 0.05)],
            vec![v(0.0, -0.5, 0.05)],
            0.01,
            fixed(0),
        ),
        "table-4" => s(
            (0..4).map(|i| v(0.3 - 0.2 * i as f64, 0.0, 0.1)).collect(),
            (0..4)
                .flat_map(|i| {
                    let x = -0.3 + 0.2 * i as f64;
                    [v(x, -0.5, 0.02), v(x, -0.35, 0.02)]
                })
                .collect(),
            0.03,
            TargetRule::Random,
        ),
        "unknown-goal" => s(bins, cubes, 0.02, TargetRule::Unknown { clearance: 0.15 }),
        "grid-8" => s(grid(4, 2, 0.10), clutter_starts(), 0.03, TargetRule::Random),
        "grid-16" => s(grid(8, 2, 0.08), clutter_starts(), 0.03, TargetRule::Random),
        "grid-32" => s(grid(8, 4, 0.07), clutter_starts(), 0.03, TargetRule::Random),
        "grid-64" => s(
            grid(16, 4, 0.05),
            clutter_starts(),
            0.03,
            TargetRule::Random,
        ),
        "grid-128" => s(
            grid(16, 8, 0.05),
            clutter_starts(),
            0.03,
            TargetRule::Random,
        ),
        "shelf-32" => s(shelf(), clutter_starts(), 0.03, TargetRule::Random),
        "random-32" => s(strewn(32, 0.05), clutter_starts(), 0.03, TargetRule::Random),
        // A ball on the straight line from the start to the true goal, halfway.
        "collinear-obstacle" => {
            with_obstacles(name, "collinear", &[ball([0.0, -0.35, 0.05], 0.04)])?
        }
        // A ball in the way of the reaches from the right-hand cubes to the right bin.
        "two-bins-obstacle" => {
            with_obstacles(name, "two-bins", &[ball([0.15, -0.15, 0.06], 0.04)])?
        }
        // A ball in the middle of the table, between the starts and the goals.
        "table-4-obstacle" => with_obstacles(name, "table-4", &[ball([0.0, -0.2, 0.06], 0.04)])?,
        other => return Err(StudyError::UnknownScene(other.to_string())),
    })
}

/// `cols` × `rows` goals `spacing` apart on the table (z = 2 cm), centred on x = 0, the near
/// row at y = 0.
fn grid(cols: usize, rows: usize, spacing: f64) -> Vec<DVec3> {
    let x0 = -0.5 * spacing * (cols - 1) as f64;
    (0..rows)
        .flat_map(|r| (0..cols).map(move |c| v(x0 + spacing * c as f64, spacing * r as f64, 0.02)))
        .collect()
}

/// A rack of three shelves 15 cm apart (z = 5, 20, 35 cm), eleven, eleven and ten objects
/// 7 cm apart along each, at y = 0.
fn shelf() -> Vec<DVec3> {
    [(0.05, 11), (0.20, 11), (0.35, 10)]
        .iter()
        .flat_map(|&(z, n)| {
            let x0 = -0.5 * 0.07 * (n - 1) as f64;
            (0..n).map(move |i| v(x0 + 0.07 * i as f64, 0.0, z))
        })
        .collect()
}

/// `n` objects strewn over a 60 × 30 cm patch of the table at least `clearance` apart,
/// from a fixed seed (the scene is the same on every run).
fn strewn(n: usize, clearance: f64) -> Vec<DVec3> {
    let mut rng = ChaCha8Rng::seed_from_u64(27);
    let mut goals: Vec<DVec3> = Vec::with_capacity(n);
    while goals.len() < n {
        let p = v(rng.gen_range(-0.3..=0.3), rng.gen_range(0.0..=0.3), 0.02);
        if goals.iter().all(|g| g.distance(p) >= clearance) {
            goals.push(p);
        }
    }
    goals
}

/// Where the operator starts in the clutter scenes: across the near side, 35 to 50 cm in
/// front of the goals.
fn clutter_starts() -> Vec<DVec3> {
    (0..4)
        .flat_map(|i| {
            let x = -0.3 + 0.2 * i as f64;
            [v(x, -0.5, 0.05), v(x, -0.35, 0.05)]
        })
        .collect()
}

/// What one trial is, fixed before any condition runs it.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSetup {
    pub start: DVec3,
    /// The first target, and the index of the goal it is (`None`: not in the goal set).
    pub target: DVec3,
    pub target_goal: Option<usize>,
    /// (step, new target, its goal index): the changes of mind, in order.
    pub changes: Vec<(usize, DVec3, usize)>,
    pub operator_seed: u64,
}

impl TrialSetup {
    /// The target the operator wants at the end.
    pub fn final_target(&self) -> DVec3 {
        self.changes.last().map_or(self.target, |c| c.1)
    }

    /// The step of the last change of mind (0 without one).
    pub fn last_change_step(&self) -> usize {
        self.changes.last().map_or(0, |c| c.0)
    }

    /// The index of the goal the operator wants at sample `k` (`None`: not a goal of the set).
    pub fn goal_at(&self, k: usize) -> Option<usize> {
        self.changes
            .iter()
            .rev()
            .find(|c| k >= c.0)
            .map_or(self.target_goal, |c| Some(c.2))
    }

    /// The goal the operator wants at sample `k`.
    pub fn target_at(&self, k: usize) -> DVec3 {
        self.changes
            .iter()
            .rev()
            .find(|c| k >= c.0)
            .map_or(self.target, |c| c.1)
    }
}

/// SplitMix64's finaliser: nearby (seed, index) pairs give unrelated streams.
pub fn mix(a: u64, b: u64) -> u64 {
    let mut z = a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A stable number for a scene's name (so a scene's trials do not depend on which other
/// scenes run).
fn scene_id(name: &str) -> u64 {
    STUDY_SCENES.iter().position(|s| *s == name).map_or_else(
        || {
            name.bytes()
                .fold(1469598103934665603u64, |h, b| mix(h, b as u64))
        },
        |i| i as u64,
    )
}

/// The `i`-th trial of `scene` for `seed`, identical for every condition.
pub fn trial_setup(scene: &Scene, i: usize, seed: u64, change_probability: f64) -> TrialSetup {
    let mut rng = ChaCha8Rng::seed_from_u64(mix(mix(seed, scene_id(&scene.trials_of)), i as u64));
    let j = scene.jitter;
    let base = scene.starts[i % scene.starts.len()];
    let mut jit = |s: f64| if s > 0.0 { rng.gen_range(-s..=s) } else { 0.0 };
    let start = base + DVec3::new(jit(j), jit(j), jit(j * 0.5));
    let n = scene.goals.len();
    let (target, target_goal, changes) = match &scene.rule {
        TargetRule::Fixed { goal, changes } => (
            scene.goals[*goal],
            Some(*goal),
            changes
                .iter()
                .map(|&(k, g)| (k, scene.goals[g], g))
                .collect(),
        ),
        TargetRule::Random => {
            let g = rng.gen_range(0..n);
            let change = (n > 1 && rng.gen_bool(change_probability)).then(|| {
                let step = rng.gen_range(30..=60);
                let other = (g + rng.gen_range(1..n)) % n;
                (step, scene.goals[other], other)
            });
            (scene.goals[g], Some(g), change.into_iter().collect())
        }
        TargetRule::Unknown { clearance } => {
            let mut p = DVec3::ZERO;
            let (lo, hi) = UNKNOWN_TARGET_REGION;
            for _ in 0..1000 {
                p = v(rng.gen_range(lo.x..hi.x), rng.gen_range(lo.y..hi.y), lo.z);
                if scene.goals.iter().all(|g| g.distance(p) >= *clearance) {
                    break;
                }
            }
            (p, None, Vec::new())
        }
    };
    TrialSetup {
        start,
        target,
        target_goal,
        changes,
        operator_seed: rng.gen(),
    }
}

/// An arm's site: its base placed so that the home configuration puts the hand at `centre`
/// (pipeline frame, m), turned by `yaw` about z (rad; at π/2 the arm reaches along +y). The
/// arm then drives to each trial's start, as [`shared_intent_core::arm::SimulatedArm::centred`]
/// does.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ArmSite {
    pub centre: [f64; 3],
    pub yaw: f64,
}

impl ArmSite {
    /// The rule that fits most scenes: home at the scene's middle, reaching along +y.
    pub fn middle_of(scene: &Scene) -> Self {
        Self {
            centre: scene.centre().to_array(),
            yaw: shared_intent_core::arm::DEFAULT_ARM_YAW,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scenes_and_setups_are_reproducible() {
        for name in STUDY_SCENES {
            let s = scene(name).unwrap_or_else(|e| panic!("{e}"));
            let a = trial_setup(&s, 3, 7, 0.5);
            assert_eq!(a, trial_setup(&s, 3, 7, 0.5));
            assert_ne!(a.operator_seed, trial_setup(&s, 3, 8, 0.5).operator_seed);
            if name == "unknown-goal" {
                assert!(a.target_goal.is_none());
                assert!(s.goals.iter().all(|g| g.distance(a.target) >= 0.15));
            }
        }
        assert!(scene("kitchen").is_err());
    }

    #[test]
    fn scene_files_load_and_bad_ones_name_the_field() {
        let text = "goals = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1], [0.0, 0.2, 0.1]]\n\
                    start = [0.0, -0.4, 0.02]\nstart_spread_m = 0.01\ngoal = 2\n\
                    changes = [{ t_s = 0.8, goal = 0 }]\n";
        let s =
            Scene::from_toml(text, "shelf", "shelf.toml", 50.0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.goals.len(), 3);
        let t = trial_setup(&s, 0, 1, 0.0);
        assert_eq!(t.target_goal, Some(2));
        assert_eq!(t.changes, vec![(40, s.goals[0], 0)]);
        assert_eq!(t.target_at(39), s.goals[2]);
        assert_eq!(t.target_at(40), s.goals[0]);
        for (bad, field) in [
            (text.replace("goal = 2", "goal = 3"), "goal: index 3"),
            (text.replace("t_s = 0.8", "t_s = -1.0"), "changes[0].t_s"),
            (
                text.replace("start_spread_m", "start_sprad_m"),
                "start_sprad_m",
            ),
            (
                "goals = [[0.0, 0.0, 0.0]]\nstart = [0.0, 0.0, 0.0]\ngoal = 0\n".into(),
                "goals: 1",
            ),
        ] {
            let e = Scene::from_toml(&bad, "x", "x.toml", 50.0)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(e.contains("x.toml") && e.contains(field), "{e}");
        }
    }

    #[test]
    fn scene_files_carry_obstacles_and_refuse_a_goal_or_start_inside_one() {
        let text = "goals = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1]]\nstart = [0.0, -0.4, 0.02]\n\
                    goal = 0\nobstacles = [{ center = [0.1, -0.2, 0.06], radius = 0.04 }]\n";
        let s = Scene::from_toml(text, "ball", "ball.toml", 50.0).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(s.obstacles.spheres().len(), 1);
        assert_eq!(s.obstacles.margin(), DEFAULT_MARGIN_M);
        let margin = Scene::from_toml(
            &format!("{text}obstacle_margin_m = 0.05\n"),
            "ball",
            "ball.toml",
            50.0,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(margin.obstacles.margin(), 0.05);
        for (bad, field) in [
            (
                text.replace("radius = 0.04", "radius = -0.04"),
                "obstacle 0: radius",
            ),
            (
                text.replace("radius = 0.04", "radius = 0.04, colour = 1"),
                "colour",
            ),
            (
                text.replace("[0.1, -0.2, 0.06]", "[0.2, 0.0, 0.1]"),
                "goals[0] lies within obstacle 0",
            ),
            (
                text.replace("[0.1, -0.2, 0.06]", "[0.0, -0.39, 0.02]"),
                "start 0",
            ),
            (
                format!("{text}obstacle_margin_m = -1.0\n"),
                "obstacle margin",
            ),
        ] {
            let e = Scene::from_toml(&bad, "x", "x.toml", 50.0)
                .err()
                .map(|e| e.to_string())
                .unwrap_or_default();
            assert!(e.contains("x.toml") && e.contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn an_obstacle_scene_draws_the_trials_of_its_scene_without_it() {
        for name in OBSTACLE_SCENES {
            let s = Scene::load(name, 50.0).unwrap_or_else(|e| panic!("{e}"));
            assert!(!s.obstacles.is_empty(), "{name}");
            let base = Scene::load(&s.trials_of, 50.0).unwrap_or_else(|e| panic!("{e}"));
            assert!(base.obstacles.is_empty() && name.starts_with(&base.name));
            assert_eq!((&s.goals, &s.starts), (&base.goals, &base.starts));
            for i in 0..10 {
                assert_eq!(trial_setup(&s, i, 7, 0.25), trial_setup(&base, i, 7, 0.25));
            }
        }
    }

    #[test]
    fn clutter_scenes_hold_their_goals_apart() {
        for (name, n, spacing) in [
            ("grid-8", 8, 0.10),
            ("grid-16", 16, 0.08),
            ("grid-32", 32, 0.07),
            ("grid-64", 64, 0.05),
            ("grid-128", 128, 0.05),
            ("shelf-32", 32, 0.07),
            ("random-32", 32, 0.05),
        ] {
            let s = Scene::load(name, 50.0).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.goals.len(), n, "{name}");
            let closest = s
                .goals
                .iter()
                .enumerate()
                .flat_map(|(i, a)| s.goals[i + 1..].iter().map(move |b| a.distance(*b)))
                .fold(f64::INFINITY, f64::min);
            assert!(closest >= spacing - 1e-12, "{name}: {closest}");
            assert!((closest - spacing).abs() < 0.02, "{name}: {closest}");
            assert!(CLUTTER_SCENES.contains(&name));
            assert!(
                n <= crate::intent::MAX_GOALS,
                "{name} does not fit the contract"
            );
        }
    }
}
