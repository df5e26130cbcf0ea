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
const CONDITIONS: [&str; 5] = ["none", "memory", "sdd", "spd", "hindsight"];
const FIELDS: [&str; 6] = [
    "success_rate",
    "time_to_goal_s",
    "path_length_m",
    "effort",
    "disagreement_rad",
    "wrong_goal_rate",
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
    let scenes = j["scenes"]
        .as_object()
        .unwrap_or_else(|| panic!("no scenes: {j}"));
    assert_eq!(scenes.len(), SCENES.len());
    for s in SCENES {
        let conds = scenes[s]["conditions"]
            .as_object()
            .unwrap_or_else(|| panic!("{s}: no conditions"));
        assert_eq!(conds.len(), CONDITIONS.len(), "{s}");
        for c in CONDITIONS {
            let r = &conds[c];
            assert_eq!(r["trials"].as_u64(), Some(2), "{s}/{c}");
            for f in FIELDS {
                let what = format!("{s}/{c}/{f}");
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
            assert!(d <= std::f64::consts::PI, "{s}/{c}: {d}");
        }
        // Without assistance the robot does exactly what the operator commands.
        let none = &conds["none"];
        assert_eq!(none["disagreement_rad"]["mean"].as_f64(), Some(0.0), "{s}");
        assert_eq!(none["mean_alpha"]["mean"].as_f64(), Some(0.0), "{s}");
    }
    for s in SCENES {
        for kind in ["paths", "metrics"] {
            let f = plots.join(format!("{kind}-{s}.png"));
            let len = std::fs::metadata(&f).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or empty", f.display());
        }
    }
    // The same seed gives the same numbers.
    let again = study(&["--trials", "2", "--json"]);
    let j2: serde_json::Value =
        serde_json::from_slice(&again.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(j["scenes"], j2["scenes"]);
}

#[test]
fn table_and_scene_selection() {
    let o = study(&["--trials", "2", "--scenes", "collinear,unknown-goal"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("collinear") && out.contains("unknown-goal"),
        "{out}"
    );
    assert!(!out.contains("two-bins"), "{out}");
    for c in CONDITIONS {
        assert!(out.contains(c), "{c} missing: {out}");
    }
}

#[test]
fn bad_input_is_refused_clearly() {
    let cases: [(&[&str], &str); 7] = [
        (&["--cruise-speed", "0.9", "--trials", "1"], "cruise_speed"),
        (
            &["--change-probability", "2", "--trials", "1"],
            "change probability",
        ),
        (&["--trials", "0"], "--trials"),
        (&["--trials", "x"], "--trials"),
        (&["--scenes", "kitchen"], "kitchen"),
        (&["--mapping", "telepathy"], "--mapping"),
        (&["--tremor=-1", "--trials", "1"], "tremor"),
    ];
    for (args, needle) in cases {
        let o = study(args);
        assert!(!o.status.success(), "{args:?} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
