//! `shared-intent study` as scripts use it: the JSON schema, sane figures, the figures on
//! disk, and clear errors for bad input.

use std::process::{Command, Output};

fn study(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_shared-intent"))
        .arg("study")
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"))
}

const SCENES: [&str; 5] = [
    "two-bins",
    "collinear",
    "unintended-right",
    "table-4",
    "unknown-goal",
];
const PROFILES: [&str; 3] = ["expert", "novice", "degraded"];
const CONDITIONS: [&str; 7] = [
    "none",
    "memory",
    "sdd",
    "spd",
    "likelihood",
    "hindsight",
    "default",
];
/// The names the issue fixed for `--json`, and the rest of each condition's figures.
const FIELDS: [&str; 10] = [
    "success_rate",
    "time_to_goal_s",
    "path_m",
    "effort_m",
    "submovements",
    "placement_error_m",
    "wrong_goal_rate",
    "disagreement_rad",
    "time_ratio",
    "effort_ratio",
];

fn num(v: &serde_json::Value, what: &str) -> Option<f64> {
    if v.is_null() {
        return None; // a mean over no successful trial
    }
    Some(
        v.as_f64()
            .unwrap_or_else(|| panic!("{what}: not a number: {v}")),
    )
}

#[test]
fn json_schema_and_sanity_with_two_trials() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let plots = dir.path().join("figs");
    let o = study(&[
        "--trials",
        "2",
        "--json",
        "--plot",
        plots.to_str().unwrap_or_default(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("stdout is not JSON: {e}"));
    let profiles = j["profiles"]
        .as_object()
        .unwrap_or_else(|| panic!("no profiles: {j}"));
    assert_eq!(profiles.len(), PROFILES.len());
    for p in PROFILES {
        let scenes = profiles[p]["scenes"]
            .as_object()
            .unwrap_or_else(|| panic!("{p}: no scenes"));
        assert_eq!(scenes.len(), SCENES.len());
        for s in SCENES {
            let conds = scenes[s]["conditions"]
                .as_object()
                .unwrap_or_else(|| panic!("{p}/{s}: no conditions"));
            assert_eq!(conds.len(), CONDITIONS.len(), "{p}/{s}");
            assert!(
                scenes[s]["model_demos"].as_u64().unwrap_or(0) >= 2,
                "{p}/{s}"
            );
            for c in CONDITIONS {
                let r = &conds[c];
                assert_eq!(r["trials"].as_u64(), Some(2), "{p}/{s}/{c}");
                for f in FIELDS {
                    let what = format!("{p}/{s}/{c}/{f}");
                    let mean = num(&r[f]["mean"], &what);
                    let (lo, hi) = (num(&r[f]["lo"], &what), num(&r[f]["hi"], &what));
                    if let (Some(m), Some(lo), Some(hi)) = (mean, lo, hi) {
                        assert!(lo <= m + 1e-12 && m <= hi + 1e-12, "{what}: {lo} {m} {hi}");
                        assert!(m >= 0.0, "{what}: {m}");
                    }
                    if f.ends_with("_rate") {
                        let m = mean.unwrap_or_else(|| panic!("{what}: a rate is always defined"));
                        assert!((0.0..=1.0).contains(&m), "{what}: {m}");
                        let k = m * 2.0;
                        assert!((k - k.round()).abs() < 1e-9, "{what}: {m} is not k/2");
                    }
                }
                let d = num(&r["disagreement_rad"]["mean"], "disagreement").unwrap_or(0.0);
                assert!(d <= std::f64::consts::PI, "{p}/{s}/{c}: {d}");
            }
            // Without assistance the robot does exactly what the operator commands, and a
            // trial paired with itself has ratio 1.
            let none = &conds["none"];
            // (u* is u clamped to the speed limit: parallel, up to rounding.)
            let d = none["disagreement_rad"]["mean"].as_f64().unwrap_or(1.0);
            assert!(d < 1e-12, "{p}/{s}: {d}");
            assert_eq!(none["mean_alpha"]["mean"].as_f64(), Some(0.0), "{p}/{s}");
            if let Some(r) = num(&none["time_ratio"]["mean"], "none time ratio") {
                assert!((r - 1.0).abs() < 1e-12, "{p}/{s}: {r}");
            }
        }
    }
    assert!(
        j["checks"].as_array().is_some_and(|c| !c.is_empty()),
        "no checks"
    );
    assert_eq!(j["default"]["method"].as_str(), Some("likelihood"));
    for p in PROFILES {
        for s in SCENES {
            for kind in ["paths", "metrics"] {
                let f = plots.join(format!("{kind}-{p}-{s}.png"));
                let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
                assert!(len > 1000, "{} missing or empty", f.display());
            }
        }
    }
    // The same seed gives the same numbers.
    let again = study(&["--trials", "2", "--json"]);
    let j2: serde_json::Value =
        serde_json::from_slice(&again.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(j["profiles"], j2["profiles"]);
}

#[test]
fn table_profile_and_scene_selection_and_files() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let scene = dir.path().join("shelf.toml");
    std::fs::write(
        &scene,
        "goals = [[0.2, 0.0, 0.1], [-0.2, 0.0, 0.1], [0.0, 0.1, 0.1]]\n\
         start = [0.0, -0.4, 0.05]\nstart_spread_m = 0.01\ngoal = 2\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let profile = dir.path().join("slow.toml");
    std::fs::write(&profile, "name = \"slow\"\nfitts_a_s = 1.5\n")
        .unwrap_or_else(|e| panic!("{e}"));
    let scenes = format!("collinear,{}", scene.display());
    let operators = format!("expert,{}", profile.display());
    let o = study(&[
        "--trials",
        "2",
        "--scene",
        &scenes,
        "--operator",
        &operators,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    for needle in ["collinear", "shelf", "expert", "slow"] {
        assert!(out.contains(needle), "{needle} missing: {out}");
    }
    assert!(
        !out.contains("two-bins") && !out.contains("novice"),
        "{out}"
    );
    for c in CONDITIONS {
        assert!(out.contains(c), "{c} missing: {out}");
    }
}

#[test]
fn bad_input_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let bad_profile = dir.path().join("bad.toml");
    std::fs::write(&bad_profile, "motor_noise = -0.5\n").unwrap_or_else(|e| panic!("{e}"));
    let bad_scene = dir.path().join("bad-scene.toml");
    std::fs::write(
        &bad_scene,
        "goals = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]\nstart = [0.0, -0.4, 0.0]\ngoal = 5\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // A goal 2 m away: no arm site reaches it.
    let far_scene = dir.path().join("far.toml");
    std::fs::write(
        &far_scene,
        "goals = [[0.0, 0.0, 0.05], [0.0, 2.0, 0.05]]\nstart = [0.0, -0.4, 0.05]\ngoal = 0\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    // A site named by the file that misses the start: checked, not replaced.
    let sited_scene = dir.path().join("sited.toml");
    std::fs::write(
        &sited_scene,
        "goals = [[0.0, 0.0, 0.05], [0.1, 0.0, 0.05]]\nstart = [0.0, -0.4, 0.05]\ngoal = 0\n\
         arm_centre = [0.0, 0.6, 0.05]\narm_yaw = 1.5707963\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (bp, bs, fs, ss) = (
        bad_profile.display().to_string(),
        bad_scene.display().to_string(),
        far_scene.display().to_string(),
        sited_scene.display().to_string(),
    );
    fn panda(scene: &str) -> Vec<&str> {
        vec![
            "--robot",
            "panda",
            "--scene",
            scene,
            "--operator",
            "novice",
            "--trials",
            "1",
        ]
    }
    let cases: [(Vec<&str>, &str); 10] = [
        (vec!["--operator", &bp, "--trials", "1"], "motor_noise"),
        (vec!["--operator", "wizard", "--trials", "1"], "wizard"),
        (vec!["--scene", &bs, "--trials", "1"], "goal: index 5"),
        (
            vec!["--change-probability", "2", "--trials", "1"],
            "change probability",
        ),
        (vec!["--trials", "0"], "--trials"),
        (vec!["--trials", "x"], "--trials"),
        (vec!["--scene", "kitchen"], "kitchen"),
        (vec!["--mapping", "telepathy"], "--mapping"),
        // Scenes the Panda cannot reach all of: refused by name before any trial, never a
        // panic in one.
        (panda(&fs), "scene far: no arm site"),
        (panda(&ss), "scene sited: arm at centre [0.0, 0.6, 0.05]"),
    ];
    for (args, needle) in cases {
        let o = study(&args);
        assert!(!o.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}

/// `study --adapt --repeats N`: N practice streams per profile and scene, each in the JSON,
/// and the table's difference at 10 approaches with its interval over them; `--practice
/// none` runs the unassisted control; `--repeats` and `--practice` mean nothing without
/// `--adapt`, and a stream count of 0 or an unknown condition is refused by name.
#[test]
fn adaptation_runs_the_streams_asked_for_and_shows_the_interval() {
    let common = [
        "--adapt",
        "--operator",
        "novice",
        "--scene",
        "two-bins",
        "--trials",
        "2",
        "--repeats",
        "2",
    ];
    let o = study(&[&common[..], &["--json"]].concat());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON ({e}): {stderr}"));
    assert_eq!(v["repeats"], 2, "{v}");
    let streams = v["adaptation_by_scene"]
        .as_array()
        .unwrap_or_else(|| panic!("no adaptation_by_scene: {v}"));
    let repeats: Vec<u64> = streams
        .iter()
        .filter_map(|c| c["repeat"].as_u64())
        .collect();
    assert_eq!(repeats, [0, 1], "{v}");
    assert_eq!(v["practice"], "default", "{v}");

    // The control: the same practice streams unassisted, named in the JSON and the table.
    let o = study(&[&common[..], &["--practice", "none", "--json"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["practice"], "none", "{v}");
    assert_eq!(v["adaptation_by_scene"][0]["practice"], "none", "{v}");

    let o = study(&common);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("at 10 − offline [95 %]"), "{stdout}");
    assert!(stdout.contains("2 repetitions"), "{stdout}");
    assert!(
        stdout.contains("Practice reaches under `default`"),
        "{stdout}"
    );
    // Each measure of the profile: a mean and its interval, lo ≤ mean ≤ hi.
    let row = stdout
        .lines()
        .find(|l| l.starts_with("| novice | accuracy |"))
        .unwrap_or_else(|| panic!("no accuracy row: {stdout}"));
    let last = row.trim_end_matches('|').rsplit('|').next().unwrap_or("");
    let nums: Vec<f64> = last
        .split(|c: char| c == '[' || c == ']' || c == ',' || c.is_whitespace())
        .filter_map(|t| t.parse().ok())
        .collect();
    assert_eq!(nums.len(), 3, "{row}");
    assert!(nums[1] <= nums[0] && nums[0] <= nums[2], "{row}");

    for (args, flag, says) in [
        (&["--repeats", "2"][..], "--repeats", "--adapt"),
        (&["--adapt", "--repeats", "0"][..], "--repeats", "0"),
        (&["--practice", "none"][..], "--practice", "--adapt"),
        (
            &["--adapt", "--practice", "sometimes"][..],
            "--practice",
            "sometimes",
        ),
    ] {
        let o = study(args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(
            stderr.contains(flag) && stderr.contains(says),
            "{args:?}: {stderr}"
        );
    }
}
