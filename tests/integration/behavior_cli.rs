//! The real binary on the bundled LASA shape: learn → model-check → rollout → field, and the
//! errors a user sees for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shared-intent"))
}

fn angle() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa/Angle.csv")
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the binary starts")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Learns a model of Angle from demos 0-3 into `dir`.
fn learn_angle(dir: &Path) -> PathBuf {
    let model = dir.join("angle.json");
    let o = run(bin()
        .args(["learn", "--demos"])
        .arg(angle())
        .arg("--out")
        .arg(&model)
        .args([
            "--train-demos",
            "0-3",
            "--subsample",
            "4",
            "--k-max",
            "6",
            "--max-iterations",
            "300",
        ]));
    assert!(o.status.success(), "learn failed: {}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("learned K=") && e.contains("train vRMSE"),
        "summary line missing: {e}"
    );
    model
}

#[test]
fn learn_check_rollout_field() {
    let dir = tempfile::tempdir().unwrap();
    let model = learn_angle(dir.path());
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(text.contains("\"format\": \"shared-intent-model\""));

    // model-check on the held-out demos, as JSON.
    let o = run(bin()
        .args(["model-check", "--model"])
        .arg(&model)
        .arg("--demos")
        .arg(angle())
        .args(["--demos-range", "4-6", "--json"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(stdout(&o).trim()).unwrap();
    for key in ["vrmse", "edot", "dtwd", "max_sym_eig", "converged_fraction"] {
        assert!(v[key].is_number(), "key {key} missing in {v}");
    }
    assert!(v["max_sym_eig"].as_f64().unwrap() < 0.0);
    assert!(v["converged_fraction"].as_f64().unwrap() >= 0.99, "{v}");
    assert!(v["vrmse"].as_f64().unwrap() < 15.0, "{v}");
    assert_eq!(v["demos"].as_u64(), Some(3));

    // Plain-text model-check.
    let o = run(bin()
        .args(["model-check", "--model"])
        .arg(&model)
        .arg("--demos")
        .arg(angle()));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("velocity RMSE"));

    // rollout to the origin and to a moved goal.
    let out = dir.path().join("roll.csv");
    let o = run(bin()
        .args(["rollout", "--model"])
        .arg(&model)
        .args([
            "--start",
            "-40,-5",
            "--max-steps",
            "20000",
            "--tolerance",
            "0.5",
            "--out",
        ])
        .arg(&out));
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("t,x,y"));
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!(last[1].hypot(last[2]) <= 0.5, "ended at {last:?}");
    let o = run(bin().args(["rollout", "--model"]).arg(&model).args([
        "--start",
        "-40,-5",
        "--goal",
        "10,10",
        "--max-steps",
        "20000",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let end: Vec<f64> = stdout(&o)
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!((end[1] - 10.0).hypot(end[2] - 10.0) < 0.01, "{end:?}");

    // A goal that changes part-way: the rollout ends at the second goal.
    let o = run(bin().args(["rollout", "--model"]).arg(&model).args([
        "--start",
        "-40,-5",
        "--goal",
        "10,10",
        "--goal-change",
        "100:-20,15",
        "--max-steps",
        "20000",
    ]));
    assert!(o.status.success(), "{}", stderr(&o));
    let end: Vec<f64> = stdout(&o)
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|c| c.parse().unwrap())
        .collect();
    assert!((end[1] + 20.0).hypot(end[2] - 15.0) < 0.01, "{end:?}");

    // field at points with a header line.
    let pts = dir.path().join("pts.csv");
    std::fs::write(&pts, "x,y\n-40,-5\n0,0\n-10,2\n").unwrap();
    let o = run(bin()
        .args(["field", "--model"])
        .arg(&model)
        .arg("--points")
        .arg(&pts));
    assert!(o.status.success(), "{}", stderr(&o));
    let s = stdout(&o);
    let rows: Vec<&str> = s.lines().collect();
    assert_eq!(rows[0], "x,y,vx,vy");
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[2], "0,0,0,0");
    // Far from the target the field points towards it.
    let r: Vec<f64> = rows[1].split(',').map(|c| c.parse().unwrap()).collect();
    assert!(r[2] * r[0] + r[3] * r[1] < 0.0, "{r:?}");
}

#[test]
fn errors_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    // Missing demonstrations file.
    let o = run(bin().args([
        "learn",
        "--demos",
        "/no/such/file.csv",
        "--out",
        "/tmp/never.json",
    ]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("/no/such/file.csv"), "{}", stderr(&o));

    // K larger than the data supports.
    let small = dir.path().join("small.csv");
    std::fs::write(
        &small,
        "demo,t,x,y\n0,0,5,5\n0,1,4,3\n0,2,3,2\n0,3,2,1\n0,4,1,0.5\n0,5,0,0\n",
    )
    .unwrap();
    let o = run(bin()
        .args(["learn", "--demos"])
        .arg(&small)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .args(["--components", "5"]));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("components need at least"),
        "{}",
        stderr(&o)
    );

    // A NaN in the file names its line.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "demo,t,x,y\n0,0,5,5\n0,1,nan,3\n0,2,0,0\n").unwrap();
    let o = run(bin()
        .args(["learn", "--demos"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("m.json")));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("line 3"), "{}", stderr(&o));

    // A truncated model file.
    let model = dir.path().join("trunc.json");
    std::fs::write(
        &model,
        "{\"format\": \"shared-intent-model\", \"version\": 1, ",
    )
    .unwrap();
    let o = run(bin()
        .args(["rollout", "--model"])
        .arg(&model)
        .args(["--start", "1,1"]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("truncated"), "{}", stderr(&o));

    // Bad --components value is refused by the parser.
    let o = run(bin().args(["learn", "--demos"]).arg(angle()).args([
        "--out",
        "/tmp/x.json",
        "--components",
        "many",
    ]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("neither `auto`"), "{}", stderr(&o));
}

#[test]
fn dimension_mismatches_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let model = learn_angle(dir.path());
    let o = run(bin()
        .args(["rollout", "--model"])
        .arg(&model)
        .args(["--start", "1,2,3"]));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("model is 2-D"), "{}", stderr(&o));
    let pts = dir.path().join("p.csv");
    std::fs::write(&pts, "1,2\n1,2,3\n").unwrap();
    let o = run(bin()
        .args(["field", "--model"])
        .arg(&model)
        .arg("--points")
        .arg(&pts));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("line 2"), "{}", stderr(&o));
}

/// The objective weights are recorded in the model file and a bad one is refused by name.
#[test]
fn learn_records_the_objective_weights_and_refuses_bad_ones() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("w.json");
    let o = run(bin()
        .args(["learn", "--demos"])
        .arg(angle())
        .arg("--out")
        .arg(&model)
        .args([
            "--train-demos",
            "0-1",
            "--subsample",
            "8",
            "--components",
            "3",
            "--max-iterations",
            "100",
            "--local-fit-weight",
            "0.2",
            "--direction-weight",
            "0.5",
        ]));
    assert!(o.status.success(), "learn failed: {}", stderr(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let tuning = &json["training"]["tuning"];
    assert_eq!(tuning["local_fit_weight"], 0.2, "{tuning}");
    assert_eq!(tuning["direction_weight"], 0.5, "{tuning}");
    for (flag, value) in [("--local-fit-weight", "-1"), ("--direction-weight", "nan")] {
        let o = run(bin()
            .args(["learn", "--demos"])
            .arg(angle())
            .arg("--out")
            .arg(dir.path().join("bad.json"))
            .arg(format!("{flag}={value}")));
        assert!(!o.status.success());
        let e = stderr(&o);
        assert!(
            e.contains(flag) && e.contains("not a finite non-negative number"),
            "{e}"
        );
        assert!(!dir.path().join("bad.json").exists());
    }
}
