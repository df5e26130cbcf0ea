//! `shared-intent scenario` and `shared-intent eval` as scripts use them: the JSON contract,
//! the plots, and a clear error for every kind of bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shared-intent"))
}

fn default_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/default")
}

fn eval(model: &Path, goals: &Path, traj: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("eval")
        .arg("--model")
        .arg(model)
        .arg("--goals")
        .arg(goals)
        .arg("--trajectories")
        .arg(traj)
        .args(extra);
    c.output()
        .unwrap_or_else(|e| panic!("cannot start the binary: {e}"))
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn json_contract_on_the_default_scene() {
    let d = default_dir();
    let o = eval(
        &d.join("model.json"),
        &d.join("goals.csv"),
        &d.join("traj.csv"),
        &["--json", "--methods", "sdd,memory"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("not JSON: {e}"));
    let methods = v["methods"]
        .as_object()
        .unwrap_or_else(|| panic!("no methods: {v}"));
    assert_eq!(methods.len(), 2);
    for m in ["sdd", "memory"] {
        let r = &v["methods"][m];
        let acc = r["accuracy"].as_f64().unwrap_or(-1.0);
        assert!((0.0..=1.0).contains(&acc), "{m}: {r}");
        for k in ["mean", "median", "max", "never"] {
            assert!(r["lag"].get(k).is_some(), "{m}: lag.{k} missing");
        }
        assert!(r["step_us"]["mean"].as_f64().is_some_and(|x| x > 0.0));
        assert!(r["step_us"]["p99"].as_f64().is_some());
        assert_eq!(r["lag"]["changes"].as_u64(), Some(8));
    }
    // On its own scene SDD beats the memory-based predictor.
    let sdd = v["methods"]["sdd"]["accuracy"].as_f64().unwrap_or(0.0);
    let mem = v["methods"]["memory"]["accuracy"].as_f64().unwrap_or(1.0);
    assert!(sdd > mem, "sdd {sdd} memory {mem}");
}

#[test]
fn scenario_then_eval_with_plots() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = tmp.path().join("collinear");
    let o = bin()
        .args(["scenario", "collinear", "--out"])
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["goals.csv", "traj.csv", "demos.csv", "model.json"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let plots = tmp.path().join("plots");
    let o = eval(
        &out.join("model.json"),
        &out.join("goals.csv"),
        &out.join("traj.csv"),
        &["--plot", plots.to_str().unwrap_or_default()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("sdd") && table.contains("amnesic"),
        "{table}"
    );
    for f in ["accuracy.png", "lag.png", "traj-approach0.png"] {
        let len = std::fs::metadata(plots.join(f))
            .map(|m| m.len())
            .unwrap_or(0);
        assert!(len > 1000, "{f}: {len} bytes");
    }
}

#[test]
fn unknown_scenario_is_refused() {
    let o = bin()
        .args(["scenario", "three-bins", "--out", "/nonexistent"])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("three-bins"), "{}", stderr(&o));
}

struct Files {
    _tmp: tempfile::TempDir,
    goals: PathBuf,
    traj: PathBuf,
}

fn files(goals: &str, traj: &str) -> Files {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let g = tmp.path().join("goals.csv");
    let t = tmp.path().join("traj.csv");
    std::fs::write(&g, goals).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(&t, traj).unwrap_or_else(|e| panic!("{e}"));
    Files {
        _tmp: tmp,
        goals: g,
        traj: t,
    }
}

const GOALS: &str = "id,x,y,z\nblue,0.2,0,0.1\nred,-0.2,0,0.1\n";

fn traj_rows(n: usize, goal: &str) -> String {
    let mut s = String::from("traj,t,x,y,z,goal\n");
    for i in 0..n {
        let f = i as f64 / n as f64;
        s.push_str(&format!(
            "a,{},{},{},0.05,{goal}\n",
            i as f64 * 0.02,
            -0.2 * f,
            -0.4 + 0.4 * f
        ));
    }
    s
}

fn fails_with(f: &Files, needles: &[&str]) {
    let o = eval(&default_dir().join("model.json"), &f.goals, &f.traj, &[]);
    assert!(!o.status.success(), "should fail");
    let e = stderr(&o);
    for n in needles {
        assert!(e.contains(n), "expected {n:?} in: {e}");
    }
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn nan_in_a_trajectory_names_its_line() {
    let t = traj_rows(30, "red");
    let mut lines: Vec<String> = t.lines().map(str::to_string).collect();
    // File line 7 is the 6th data row.
    lines[6] = "a,0.1,NaN,-0.3,0.05,red".into();
    let f = files(GOALS, &(lines.join("\n") + "\n"));
    fails_with(&f, &["traj.csv", "line 7", "not finite"]);
}

#[test]
fn unknown_goal_id_is_named() {
    let t = traj_rows(30, "green");
    fails_with(&files(GOALS, &t), &["\"green\"", "line 2", "blue, red"]);
}

#[test]
fn fewer_than_two_goals() {
    let f = files("id,x,y,z\nblue,0.2,0,0.1\n", &traj_rows(30, "blue"));
    fails_with(&f, &["goals.csv", "at least 2 goals"]);
}

#[test]
fn dimension_mismatches() {
    // 2-D goals against the 3-D model.
    let f = files(
        "id,x,y\nblue,0.2,0\nred,-0.2,0\n",
        "traj,t,x,y,goal\na,0,0,0,red\n",
    );
    fails_with(&f, &["dimension mismatch", "3-D", "2-D"]);
    // 3-D goals with 2-D trajectories.
    let f = files(GOALS, "traj,t,x,y,goal\na,0,0,0,red\n");
    fails_with(&f, &["dimension mismatch", "traj.csv"]);
}

#[test]
fn short_trajectories_are_reported_not_hidden() {
    let mut t = traj_rows(40, "red");
    for i in 0..5 {
        t.push_str(&format!("short,{},0,-0.3,0.05,blue\n", i as f64 * 0.02));
    }
    let f = files(GOALS, &t);
    let o = eval(
        &default_dir().join("model.json"),
        &f.goals,
        &f.traj,
        &["--json"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("short"), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
    assert_eq!(v["short_trajectories"][0], "short");
    // 40 samples, N = 12: 29 scored; the short one contributes none.
    assert_eq!(v["methods"]["sdd"]["scored"].as_u64(), Some(29));
}

#[test]
fn non_contiguous_and_non_increasing_rows() {
    let t = "traj,t,x,y,z,goal\na,0,0,0,0,red\nb,0,0,0,0,red\na,0.02,0,0,0,red\n";
    fails_with(&files(GOALS, t), &["line 4", "not contiguous"]);
    let t = "traj,t,x,y,z,goal\na,0,0,0,0,red\na,0,0,0,0,red\n";
    fails_with(&files(GOALS, t), &["line 3", "does not increase"]);
}

#[test]
fn bad_window_names_the_field() {
    let d = default_dir();
    let o = eval(
        &d.join("model.json"),
        &d.join("goals.csv"),
        &d.join("traj.csv"),
        &["--window", "1"],
    );
    assert!(!o.status.success());
    assert!(stderr(&o).contains("window"), "{}", stderr(&o));
}
