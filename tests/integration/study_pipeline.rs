//! `study --pipeline`: trials of the closed-loop study run by the four real services over
//! iceoryx2, with the operator steering the robot it sees on the actuator's robot-state
//! topic, agree one by one with the same trials run in process: tightly with the twin that
//! replays what the pipeline could not know (the first command) and did not have in time
//! (the intents its log flags stale), and in verdicts and mean α with the study's own trial,
//! whose closed loop a one-sample difference moves without bound.
//!
//! Each trial starts its own pipeline under this test's prefix (the pipeline lock is held
//! throughout). The run lasts about 5 s per trial (real time at 50 Hz: ~3-5 s to the goal for
//! the novice, its 0.5 s dwell, the services' start and stop), ~30 s here.

use crate::common;

use std::process::Command;

fn trials(j: &serde_json::Value) -> Vec<(String, serde_json::Value)> {
    j["results"]
        .as_array()
        .unwrap_or_else(|| panic!("no results: {j}"))
        .iter()
        .flat_map(|r| {
            let c = r["condition"].as_str().unwrap_or_default().to_string();
            r["trials"]
                .as_array()
                .cloned()
                .unwrap_or_default()
                .into_iter()
                .map(move |t| (c.clone(), t))
        })
        .collect()
}

fn f(v: &serde_json::Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} is not a number in {v}"))
}

#[test]
fn pipeline_trials_agree_with_the_in_process_study() {
    let _pipeline = common::pipeline_lock();
    let prefix = common::unique_prefix("study_pipe");
    let dir = common::tmp();
    let out = Command::new(common::EXE)
        .args([
            "study",
            "--pipeline",
            "2",
            "--scenes",
            "two-bins",
            "--conditions",
            "none,default",
            "--prefix",
            &prefix,
            "--log-dir",
            common::s(dir.path()),
            "--json",
        ])
        .output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    // The command itself fails when a trial disagrees beyond the tolerance.
    assert!(out.status.success(), "study --pipeline failed: {stderr}");
    let j: serde_json::Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {stderr}"));
    let tol = f(&j["tolerance"], "time_s");
    let twin_tol = f(&j["tolerance"], "twin_time_s");
    // The documented limits (`study_pipeline::Tolerance`): 7.5 and 5 periods at 50 Hz.
    assert!(tol > 0.0 && tol <= 0.15, "{tol}");
    assert!(twin_tol > 0.0 && twin_tol <= 0.1, "{twin_tol}");
    let all = trials(&j);
    assert_eq!(all.len(), 4, "{j}");
    for (cond, t) in &all {
        let (a, twin, b) = (&t["in_process"], &t["twin"], &t["pipeline"]);
        assert_eq!(t["matches_twin"], true, "{cond}: {t}");
        // The twin replayed the steps the pipeline's log flags intent-stale.
        let missed = t["intent_missed"]
            .as_array()
            .unwrap_or_else(|| panic!("no intent_missed: {t}"));
        // (Blend counts every stale command it sent, the log only those actuate executed.)
        let stale = t["stale_commands"].as_u64().unwrap_or(0);
        assert!(missed.len() as u64 <= stale, "{t}");
        // The twin differs from the pipeline by its timing only: the same effort to 2 %.
        let dtwin = (f(b, "time_to_goal_s") - f(twin, "time_to_goal_s")).abs();
        assert!(
            dtwin <= twin_tol + 1e-9,
            "{cond}: {dtwin} s from the twin: {t}"
        );
        let de = (f(b, "effort_m") - f(twin, "effort_m")).abs() / f(twin, "effort_m");
        assert!(de <= 0.02, "{cond}: effort {de} from the twin: {t}");
        assert_eq!(a["success"], true, "{cond}: {t}");
        assert_eq!(b["success"], a["success"], "{cond}: {t}");
        assert_eq!(b["wrong_goal"], a["wrong_goal"], "{cond}: {t}");
        // How far the study's own trial is, beside the tolerance it is reported against.
        let dt = (f(b, "time_to_goal_s") - f(a, "time_to_goal_s")).abs();
        eprintln!("{cond}: {dt:.2} s from the study's trial (reported against {tol} s)");
        // The pipeline really carried the trial: a command per pose until the operator let go.
        let commands = t["commands"].as_u64().unwrap_or(0) as f64;
        assert!(
            commands >= f(b, "time_to_goal_s") * 50.0,
            "{cond}: {commands} commands: {t}"
        );
        match cond.as_str() {
            // Unassisted, the pipeline and its twin integrate the same commands on the same
            // clock: the same path to a few mm. (The study's own trial runs on the nominal
            // clock, which a loaded host moves the pipeline off: 2.7 cm once under CI.)
            "none" => {
                assert_eq!(f(b, "mean_alpha"), 0.0, "{t}");
                let dp = (f(b, "path_m") - f(twin, "path_m")).abs();
                assert!(
                    dp < 0.005,
                    "unassisted paths differ from the twin's by {dp} m: {t}"
                );
            }
            // Assisted (run's own arbitration), as much through the pipeline as in process.
            "default" => {
                assert!(f(a, "mean_alpha") > 0.1, "{t}");
                assert!((f(b, "mean_alpha") - f(a, "mean_alpha")).abs() < 0.1, "{t}");
            }
            other => panic!("unexpected condition {other}"),
        }
    }
    // Every trial left its command log, and its pipeline nothing behind in shared memory.
    assert!(dir.path().join("model-novice-two-bins.json").exists());
    for cond in ["none", "default"] {
        for i in 0..2 {
            let log = dir.path().join(format!("novice-two-bins-{cond}-{i}.csv"));
            assert!(log.exists(), "{} missing", log.display());
            let trial_prefix = format!("{prefix}_novice_two_bins_{cond}_{i}");
            let left = common::left_behind(&trial_prefix);
            assert!(left.is_empty(), "{trial_prefix} left {left:?}");
        }
    }
}

#[test]
fn what_the_pipeline_cannot_run_is_refused_by_name() {
    let o = Command::new(common::EXE)
        .args(["study", "--pipeline", "1", "--conditions", "hindsight"])
        .output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"));
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("hindsight"), "{e}");
    let o = Command::new(common::EXE)
        .args([
            "study",
            "--pipeline",
            "1",
            "--mapping",
            "velocity",
            "--conditions",
            "none",
        ])
        .output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"));
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("position control"), "{e}");
}

/// `study --pipeline N` with `args`, as JSON; panics with stderr when it fails.
fn pipeline_study(
    prefix: &str,
    dir: &std::path::Path,
    scenes: &str,
    args: &[&str],
) -> serde_json::Value {
    let out = Command::new(common::EXE)
        .args(["study", "--pipeline", "2", "--operator", "novice"])
        .args(["--scenes", scenes, "--conditions", "none,default"])
        .args(["--prefix", prefix, "--log-dir", common::s(dir), "--json"])
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "study --pipeline {args:?} failed: {stderr}"
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {stderr}"))
}

/// Every trial of `scene` in a comparison, in the study's order (condition, then trial), so
/// two comparisons of the same scenes and seed pair up: the prediction accuracy over the
/// commands that had their intent, and how many did not. A command blend passed through
/// for want of a fresh intent (`stale_commands`, flagged INTENT_STALE) names no goal, so it
/// counts against `prediction_accuracy`; leaving it out measures what was predicted, not
/// how busy the host was.
fn accuracies(j: &serde_json::Value, scene: &str) -> Vec<(f64, u64)> {
    let of_scene: Vec<(f64, u64)> = j["results"]
        .as_array()
        .unwrap_or_else(|| panic!("no results: {j}"))
        .iter()
        .filter(|r| r["scene"] == scene)
        .flat_map(|r| r["trials"].as_array().cloned().unwrap_or_default())
        .map(|t| {
            let commands = f(&t, "commands");
            let stale = f(&t, "stale_commands");
            assert!(stale < commands, "no command with an intent: {t}");
            let right = f(&t, "prediction_accuracy") * commands;
            (right / (commands - stale), stale as u64)
        })
        .collect();
    assert!(!of_scene.is_empty(), "no trial of {scene}: {j}");
    of_scene
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The same trials with PyBullet's Panda in actuate's place (`--robot pybullet`): the arm,
/// which nobody here wrote, at the site the study chose for each scene (`table-4`'s is not the
/// middle-of-scene rule's), carries every trial to the in-process study's verdicts on the
/// Rust Panda, takes every command, refuses none, keeps every joint inside Franka's limits
/// and follows its commanded path; and the assistance predicts as well as on actuate's point
/// with the same seed, over the commands that had their intent (the median gap by trial
/// within 2 points, the pooled one within 10).
#[test]
fn pipeline_trials_on_pybullets_panda_reach_the_studys_verdicts() {
    let Some(python) = common::peers::python_with_pybullet() else {
        return;
    };
    let _pipeline = common::pipeline_lock();
    let prefix = common::unique_prefix("study_pyb");
    let dir = common::tmp();
    let arm = pipeline_study(
        &prefix,
        dir.path(),
        "two-bins,table-4",
        &["--robot", "pybullet", "--python", &python],
    );
    assert_eq!(arm["robot"], "pybullet", "{arm}");
    let all = trials(&arm);
    assert_eq!(all.len(), 8, "{arm}");
    for (cond, t) in &all {
        let (a, b, o) = (&t["in_process"], &t["pipeline"], &t["arm"]);
        assert!(t["twin"].is_null(), "{cond}: two arms have no twin: {t}");
        assert_eq!(a["success"], true, "{cond}: {t}");
        assert_eq!(b["success"], true, "{cond}: {t}");
        assert_eq!(b["wrong_goal"], a["wrong_goal"], "{cond}: {t}");
        assert_eq!(o["within_limits"], true, "{cond}: {t}");
        assert_eq!(o["commands_refused"], 0, "{cond}: {t}");
        // Commands from the first pose until the operator let go, at 50 Hz.
        let taken = f(o, "commands_taken");
        assert!(taken >= f(b, "time_to_goal_s") * 50.0, "{cond}: {t}");
        // Placed with room to spare, the arm follows: within a couple of centimetres, not the
        // decimetres of an arm held back at the edge of its reach (0.45 m when it was placed
        // at the start). Under `default` the plan leads the operator at up to 3× its speed
        // (to the 0.5 m/s limit), and PyBullet's controller trails a faster command further:
        // 12 mm p50 there, under 5 mm unassisted.
        assert!(f(o, "tracking_p50_m") < 0.02, "{cond}: {t}");
        assert!(f(o, "tracking_p99_m") < 0.05, "{cond}: {t}");
    }
    let point = pipeline_study(
        &format!("{prefix}_pt"),
        dir.path(),
        "two-bins",
        &["--robot", "point"],
    );
    assert_eq!(point["robot"], "point", "{point}");
    let (arm_trials, point_trials) = (accuracies(&arm, "two-bins"), accuracies(&point, "two-bins"));
    assert_eq!(arm_trials.len(), point_trials.len(), "{arm}\n{point}");
    let on_arm: Vec<f64> = arm_trials.iter().map(|t| t.0).collect();
    let on_point: Vec<f64> = point_trials.iter().map(|t| t.0).collect();
    eprintln!(
        "prediction accuracy over the commands with an intent in the same {} two-bins trials: PyBullet's Panda {:.1} %, actuate's point {:.1} %; by trial (accuracy, commands without an intent) {arm_trials:.3?} and {point_trials:.3?}",
        on_arm.len(),
        mean(&on_arm) * 100.0,
        mean(&on_point) * 100.0
    );
    // Paired by trial (same seed, same operator): the median gap is at most 2 points. The
    // closed loop runs on wall-clock time, so on a loaded host one trial's prediction may
    // switch some steps earlier or later on one side (one trial of 146 commands moved by
    // 5 points between two runs on the same robot); the median leaves one such trial out
    // and the pooled gap, bounded at 10 points, still catches an arm that costs prediction
    // in general.
    let mut gaps: Vec<f64> = on_arm
        .iter()
        .zip(&on_point)
        .map(|(a, p)| (a - p).abs())
        .collect();
    gaps.sort_by(f64::total_cmp);
    let median_gap = (gaps[(gaps.len() - 1) / 2] + gaps[gaps.len() / 2]) / 2.0;
    assert!(
        median_gap <= 0.02,
        "median gap by trial {median_gap}: PyBullet {arm_trials:?}, point {point_trials:?}"
    );
    assert!(
        (mean(&on_arm) - mean(&on_point)).abs() <= 0.10,
        "PyBullet {arm_trials:?}, point {point_trials:?}"
    );
}
