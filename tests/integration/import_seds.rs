//! `import-seds` on files in the SEDS toolbox's export layout, through the real binary.

use std::process::Command;

use glam::DVec3;
use shared_intent::behavior::seds_import::write_seds_text;
use shared_intent::behavior::{Component, Gmr, Model, SedsParams};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shared-intent"))
}

/// A 2-D model in millimetres, as a LASA-trained SEDS model would be.
fn params() -> SedsParams {
    SedsParams {
        dim: 2,
        components: vec![
            Component {
                prior: 0.3,
                mu_x: vec![-150.0, 60.0],
                sigma_x: vec![1600.0, 300.0, 300.0, 900.0],
                a: vec![-1.8, 0.6, -0.8, -1.2],
            },
            Component {
                prior: 0.7,
                mu_x: vec![-40.0, 10.0],
                sigma_x: vec![400.0, 0.0, 0.0, 200.0],
                a: vec![-2.2, -0.3, 0.3, -1.6],
            },
        ],
    }
}

#[test]
fn imported_model_has_the_same_field_in_metres() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("SEDS_params.txt");
    let out = dir.path().join("model.json");
    std::fs::write(&input, write_seds_text(&params(), 1.0)).unwrap();
    let o = bin()
        .args(["import-seds", "--unit", "mm", "--input"])
        .arg(&input)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(stderr.contains("stable"), "{stderr}");
    let model = Model::load(&out).unwrap();
    assert_eq!(model.preprocessing.length_unit, "m");
    let original = Gmr::new(&params()).unwrap();
    for p in [DVec3::new(-100.0, 50.0, 0.0), DVec3::new(20.0, -70.0, 0.0)] {
        let v_mm = original.velocity(p);
        let v_m = model.gmr().velocity(p * 1e-3);
        assert!(
            (v_m * 1e3 - v_mm).length() < 1e-9 * v_mm.length(),
            "{v_m} vs {v_mm}"
        );
    }
}

#[test]
fn malformed_and_unstable_files_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("bad.txt");
    let out = dir.path().join("model.json");
    let run = |text: &str| {
        std::fs::write(&input, text).unwrap();
        let o = bin()
            .args(["import-seds", "--input"])
            .arg(&input)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let good = write_seds_text(&params(), 1.0);
    let e = run(&good.replacen("4 2", "4 2\nabc", 1));
    assert!(
        e.contains("bad.txt") && e.contains("line 2") && e.contains("Priors[0]"),
        "{e}"
    );

    let mut unstable = params();
    unstable.components[0].a = vec![0.4, 0.0, 0.0, -1.0];
    let e = run(&write_seds_text(&unstable, 1.0));
    assert!(e.contains("not globally asymptotically stable"), "{e}");
    assert!(!out.exists(), "no model may be written for a refused file");
}
