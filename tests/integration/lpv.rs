//! The LPV-DS learner through the real binary on the bundled LASA shape: `learn --learner
//! lpv` writes a model that records its learner and its Lyapunov matrix P, `model-check`
//! reports the Lyapunov condition and the grid rollouts, old model files (no learner field)
//! still load as SEDS, and a file whose certificate is broken is refused naming the field.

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

fn learn(dir: &Path, learner: &str) -> PathBuf {
    let model = dir.join(format!("angle-{learner}.json"));
    let o = run(bin()
        .args(["learn", "--learner", learner, "--demos"])
        .arg(angle())
        .arg("--out")
        .arg(&model)
        .args(["--train-demos", "0-3", "--subsample", "2", "--k-max", "8"]));
    assert!(o.status.success(), "learn failed: {}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("({learner}, mse)")),
        "summary names no learner: {}",
        stderr(&o)
    );
    model
}

fn check(model: &Path) -> serde_json::Value {
    let o = run(bin()
        .args(["model-check", "--model"])
        .arg(model)
        .arg("--demos")
        .arg(angle())
        .args(["--demos-range", "4-6", "--json"]));
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap()
}

#[test]
fn lpv_model_records_its_certificate_and_checks_stable() {
    let dir = tempfile::tempdir().unwrap();
    let model = learn(dir.path(), "lpv");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    assert_eq!(file["learner"], "lpv");
    let p: Vec<f64> = file["lyapunov"]
        .as_array()
        .expect("an LPV-DS model file carries P")
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(p.len(), 4);
    // P symmetric positive definite (2×2: positive trace and determinant).
    assert!((p[1] - p[2]).abs() < 1e-12 && p[0] > 0.0 && p[0] * p[3] - p[1] * p[2] > 0.0);

    let v = check(&model);
    assert_eq!(v["learner"], "lpv");
    let eig = v["lyapunov_max_eig"].as_f64().unwrap();
    assert!(eig < 0.0, "max eig(AᵀP + PA) = {eig}");
    // The same figure recomputed here from the file, independently of the crate.
    let mut worst = f64::NEG_INFINITY;
    for c in file["params"]["components"].as_array().unwrap() {
        let a: Vec<f64> = c["a"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        // M = AᵀP + PA, symmetric 2×2.
        let m00 = 2.0 * (a[0] * p[0] + a[2] * p[2]);
        let m11 = 2.0 * (a[1] * p[1] + a[3] * p[3]);
        let m01 = a[0] * p[1] + a[2] * p[3] + p[0] * a[1] + p[1] * a[3];
        let mean = 0.5 * (m00 + m11);
        let max = mean + (0.25 * (m00 - m11).powi(2) + m01 * m01).sqrt();
        worst = worst.max(max);
    }
    assert!(
        (worst - eig).abs() <= 1e-9 * eig.abs().max(1.0),
        "model-check says {eig}, the file gives {worst}"
    );
    assert_eq!(v["converged_fraction"].as_f64(), Some(1.0), "{v}");
    assert!(v["vrmse"].as_f64().unwrap() < 15.0, "{v}");
}

#[test]
fn a_seds_model_without_a_learner_field_still_loads_as_seds() {
    let dir = tempfile::tempdir().unwrap();
    let model = learn(dir.path(), "seds");
    let mut file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let obj = file.as_object_mut().unwrap();
    assert!(obj.get("lyapunov").is_none(), "a SEDS file needs no P");
    // Files written before the learner existed have no such field.
    obj.remove("learner");
    obj.get_mut("training")
        .and_then(|t| t.as_object_mut())
        .map(|t| t.remove("lpv"));
    let old = dir.path().join("old.json");
    std::fs::write(&old, serde_json::to_string_pretty(&file).unwrap()).unwrap();
    let v = check(&old);
    assert_eq!(v["learner"], "seds");
    assert!(v["lyapunov_max_eig"].as_f64().unwrap() < 0.0);
    assert_eq!(v["lyapunov_max_eig"], v["max_sym_eig"]);
}

#[test]
fn a_broken_certificate_is_refused_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let model = learn(dir.path(), "lpv");
    let text = std::fs::read_to_string(&model).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 3] = [
        (
            "not positive definite",
            |f| f["lyapunov"] = serde_json::json!([1.0, 0.0, 0.0, -1.0]),
            "lyapunov",
        ),
        (
            "wrong size",
            |f| f["lyapunov"] = serde_json::json!([1.0, 0.0, 1.0]),
            "lyapunov",
        ),
        (
            // A positive-definite P for which the first component's A breaks AᵀP + PA ≺ 0.
            "unstable component",
            |f| {
                f["params"]["components"][0]["a"] = serde_json::json!([1.0, 0.0, 0.0, 1.0]);
            },
            "components[0]",
        ),
    ];
    for (what, edit, field) in cases {
        let mut file: serde_json::Value = serde_json::from_str(&text).unwrap();
        edit(&mut file);
        let bad = dir.path().join("bad.json");
        std::fs::write(&bad, serde_json::to_string_pretty(&file).unwrap()).unwrap();
        let o = run(bin()
            .args(["model-check", "--model"])
            .arg(&bad)
            .arg("--demos")
            .arg(angle()));
        assert!(!o.status.success(), "{what}: accepted");
        let e = stderr(&o);
        assert!(
            e.contains("bad.json") && e.contains(field),
            "{what}: message names neither the file nor {field}: {e}"
        );
        assert!(!e.contains("panicked"), "{what}: {e}");
    }
}
