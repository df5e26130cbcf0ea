//! Bad files and bad configuration are refused at start, through the real binary: exit code
//! non-zero, no panic, and a message that names the file and the field (and the line where
//! the format has lines). Library-level cases live in behavior_model_file.rs,
//! behavior_demos.rs and the config unit tests; this file checks what a user sees.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use serde_json::{json, Value};

const EXE: &str = env!("CARGO_BIN_EXE_shared-intent");

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// Runs the binary, which must exit within `timeout` (a file that was wrongly accepted would
/// otherwise start a service that runs forever), and returns its stderr after checking it
/// failed without a panic.
fn refused(args: &[&str]) -> String {
    let mut child = Command::new(EXE)
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the binary");
    let mut pipe = child.stderr.take().expect("stderr pipe");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    });
    let until = Instant::now() + Duration::from_secs(30);
    let status = loop {
        if let Some(s) = child.try_wait().expect("try_wait") {
            break s;
        }
        if Instant::now() > until {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} was not refused: still running after 30 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let err = reader.join().unwrap_or_default();
    assert!(!status.success(), "{args:?} was accepted; stderr:\n{err}");
    assert!(!err.contains("panicked"), "{args:?} panicked:\n{err}");
    assert!(err.contains("error"), "{args:?}: no error message:\n{err}");
    // `--nocapture` lists every case with the message a user gets (BENCHMARKS.md, reliability section).
    eprintln!(
        "CASE {}\n  {}",
        args.join(" "),
        err.trim().replace('\n', "\n  ")
    );
    err
}

fn assert_names(err: &str, parts: &[&str]) {
    for p in parts {
        assert!(err.contains(p), "message lacks {p:?}:\n{err}");
    }
}

fn default_model() -> Value {
    let text = std::fs::read_to_string(repo("data/default/model.json")).expect("default model");
    serde_json::from_str(&text).expect("default model is JSON")
}

fn write(dir: &Path, name: &str, bytes: impl AsRef<[u8]>) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write test file");
    p
}

/// `model-check` with this model file; refused before any demo is read.
fn model_check(model: &Path) -> String {
    let demos = repo("data/default/demos.csv");
    refused(&[
        "model-check",
        "--model",
        model.to_str().unwrap_or_default(),
        "--demos",
        demos.to_str().unwrap_or_default(),
    ])
}

/// Writes a hand-edited copy of the default model and checks the refusal names the file and
/// every part given.
fn edited(dir: &Path, name: &str, edit: impl FnOnce(&mut Value), parts: &[&str]) -> String {
    let mut m = default_model();
    edit(&mut m);
    let p = write(
        dir,
        name,
        serde_json::to_string_pretty(&m).unwrap_or_default(),
    );
    let err = model_check(&p);
    assert_names(&err, &[name]);
    assert_names(&err, parts);
    err
}

#[test]
fn random_bytes_as_a_model_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
    for i in 0..8 {
        let len = rng.gen_range(1..4096);
        let bytes: Vec<u8> = if i % 2 == 0 {
            (0..len).map(|_| rng.gen()).collect()
        } else {
            // Printable text, so it gets past the UTF-8 check and into the JSON parser.
            (0..len).map(|_| rng.gen_range(b' '..=b'~')).collect()
        };
        let name = format!("random{i}.json");
        let err = model_check(&write(dir.path(), &name, &bytes));
        assert_names(&err, &[&name, "line"]);
        assert!(
            err.contains("corrupt") || err.contains("truncated"),
            "random file {i}: {err}"
        );
    }
}

#[test]
fn truncated_models_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read(repo("data/default/model.json")).unwrap();
    let n = text.len();
    for cut in [0, 1, 17, n / 10, n / 3, n / 2, 9 * n / 10, n - 2] {
        let name = format!("cut{cut}.json");
        let err = model_check(&write(dir.path(), &name, &text[..cut]));
        assert_names(&err, &[&name, "truncated", "line"]);
    }
}

#[test]
fn wrong_format_and_version_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    edited(
        d,
        "v2.json",
        |m| m["version"] = json!(2),
        &["version 2", "reads version 1"],
    );
    edited(d, "v0.json", |m| m["version"] = json!(0), &["version 0"]);
    edited(
        d,
        "vstr.json",
        |m| m["version"] = json!("1"),
        &["version missing"],
    );
    edited(
        d,
        "vnone.json",
        |m| {
            m.as_object_mut().map(|o| o.remove("version"));
        },
        &["version missing"],
    );
    edited(
        d,
        "fmt.json",
        |m| m["format"] = json!("gmm"),
        &["format field is \"gmm\""],
    );
    let err = model_check(&write(d, "array.json", "[1, 2, 3]"));
    assert_names(&err, &["array.json", "not a shared-intent model file"]);
}

#[test]
fn hand_edited_parameters_are_refused_by_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let c = |m: &mut Value, k: usize| -> Value { m["params"]["components"][k].take() };
    let set = |m: &mut Value, k: usize, field: &str, v: Value| {
        m["params"]["components"][k][field] = v;
    };
    // A^k made unstable: one positive eigenvalue of A + Aᵀ in component 2.
    edited(
        d,
        "unstable.json",
        |m| {
            set(
                m,
                2,
                "a",
                json!([0.5, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]),
            )
        },
        &[
            "not globally asymptotically stable",
            "components[2].a",
            "is 1",
        ],
    );
    // Marginally stable (eigenvalue exactly 0) is not enough.
    edited(
        d,
        "marginal.json",
        |m| {
            set(
                m,
                0,
                "a",
                json!([0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0]),
            )
        },
        &["components[0].a", "must be < 0"],
    );
    edited(
        d,
        "negprior.json",
        |m| set(m, 1, "prior", json!(-0.2)),
        &["params.components[1].prior", "must be positive"],
    );
    edited(
        d,
        "zeroprior.json",
        |m| set(m, 0, "prior", json!(0.0)),
        &["params.components[0].prior"],
    );
    edited(
        d,
        "priorsum.json",
        |m| set(m, 0, "prior", json!(0.9)),
        &["prior", "must sum to 1"],
    );
    edited(
        d,
        "asym.json",
        |m| {
            set(
                m,
                3,
                "sigma_x",
                json!([1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
            )
        },
        &["params.components[3].sigma_x", "not symmetric"],
    );
    edited(
        d,
        "notpd.json",
        |m| {
            set(
                m,
                1,
                "sigma_x",
                json!([1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]),
            )
        },
        &["params.components[1].sigma_x", "not positive definite"],
    );
    edited(
        d,
        "zerosigma.json",
        |m| set(m, 1, "sigma_x", json!(vec![0.0; 9])),
        &["params.components[1].sigma_x", "not positive definite"],
    );
    edited(
        d,
        "mulen.json",
        |m| set(m, 0, "mu_x", json!([0.1, 0.2])),
        &["params.components[0].mu_x", "must have 3 values, got 2"],
    );
    edited(
        d,
        "alen.json",
        |m| set(m, 4, "a", json!([-1.0, 0.0, 0.0, -1.0])),
        &["params.components[4].a", "must have 9 values, got 4"],
    );
    // Found by reliability_props: A^k with an entry of -1e300 is "stable" yet makes f̂
    // overflow to -inf at ordinary far positions.
    edited(
        d,
        "huge_a.json",
        |m| m["params"]["components"][1]["a"][0] = json!(-1e300),
        &["params.components[1].a", "value 0 (-1e300) is beyond"],
    );
    edited(
        d,
        "dim4.json",
        |m| {
            m["dim"] = json!(4);
            m["params"]["dim"] = json!(4);
        },
        &["params.dim", "must be 2 or 3, got 4"],
    );
    edited(
        d,
        "dim2.json",
        |m| {
            m["dim"] = json!(2);
            m["params"]["dim"] = json!(2);
        },
        &["params.components[0].mu_x", "must have 2 values, got 3"],
    );
    edited(
        d,
        "dimmismatch.json",
        |m| m["dim"] = json!(2),
        &["dim", "says 2 but params.dim is 3"],
    );
    edited(
        d,
        "nocomp.json",
        |m| m["params"]["components"] = json!([]),
        &["params.components", "got 0"],
    );
    edited(
        d,
        "manycomp.json",
        |m| {
            let one = c(m, 0);
            m["params"]["components"] = Value::Array(vec![one; 1000]);
        },
        &["params.components", "got 1000"],
    );
    edited(
        d,
        "strprior.json",
        |m| set(m, 0, "prior", json!("0.2")),
        &["field params.components[0].prior", "invalid type", "line"],
    );
    edited(
        d,
        "nullmu.json",
        |m| set(m, 2, "mu_x", Value::Null),
        &["field params.components[2].mu_x", "line"],
    );
    // A typo must not fall back silently to a default.
    edited(
        d,
        "typo.json",
        |m| {
            let p = m["params"]["components"][0]["prior"].clone();
            let comp = m["params"]["components"][0].as_object_mut();
            if let Some(o) = comp {
                o.remove("prior");
                o.insert("priors".into(), p);
            }
        },
        &["unknown field `priors`", "line"],
    );
    edited(
        d,
        "typo_pre.json",
        |m| m["preprocessing"]["smoothing_windw"] = json!(5),
        &["field preprocessing.smoothing_windw", "unknown field"],
    );
    edited(
        d,
        "extra.json",
        |m| m["comment"] = json!("hand edited"),
        &["unknown field `comment`"],
    );
    edited(
        d,
        "typo_tuning.json",
        |m| m["training"]["tuning"]["detla"] = json!(0.5),
        &["field training.tuning.detla", "unknown field"],
    );
}

#[test]
fn non_finite_numbers_in_a_model_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo("data/default/model.json")).unwrap();
    let first_prior = text
        .find("\"prior\": ")
        .map(|i| i + "\"prior\": ".len())
        .unwrap();
    let end = first_prior + text[first_prior..].find([',', '\n']).unwrap();
    let line = text[..first_prior].matches('\n').count() + 1;
    for (name, v) in [
        ("nan.json", "NaN"),
        ("inf.json", "1e999"),
        ("minf.json", "-inf"),
    ] {
        let edited = format!("{}{v}{}", &text[..first_prior], &text[end..]);
        let err = model_check(&write(dir.path(), name, edited));
        assert_names(&err, &[name, "corrupt", &format!("line {line}")]);
    }
}

#[test]
fn every_command_that_takes_a_model_refuses_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let mut m = default_model();
    m["params"]["components"][1]["a"] = json!([1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]);
    let bad = write(dir.path(), "bad_model.json", m.to_string());
    let bad = bad.to_str().unwrap_or_default();
    let prefix = format!("si_test_relfiles_{}", std::process::id());
    let cases: Vec<Vec<&str>> = vec![
        vec!["infer", "--model", bad, "--prefix", &prefix, "--quiet"],
        vec![
            "run",
            "--model",
            bad,
            "--duration",
            "1",
            "--prefix",
            &prefix,
        ],
        vec!["rollout", "--model", bad, "--start", "0.1,0.1,0.1"],
        vec!["field", "--model", bad, "--points", "none.csv"],
    ];
    for args in cases {
        let err = refused(&args);
        assert_names(&err, &["bad_model.json", "components[1].a"]);
    }
}

/// `run --print-config` loads and validates exactly what every service would, then exits;
/// a config wrongly accepted therefore cannot start anything.
fn config_refused(dir: &Path, name: &str, toml: &str, parts: &[&str]) -> String {
    let p = write(dir, name, toml);
    let err = refused(&[
        "run",
        "--config",
        p.to_str().unwrap_or_default(),
        "--print-config",
    ]);
    assert_names(&err, &[name]);
    assert_names(&err, parts);
    err
}

#[test]
fn invalid_config_values_name_file_line_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "rate_neg.toml",
            "prefix = \"a\"\nrate_hz = -50.0\n",
            &["line 2", "field rate_hz", "got -50"],
        ),
        (
            "rate_zero.toml",
            "rate_hz = 0.0\n",
            &["line 1", "field rate_hz"],
        ),
        (
            "rate_nan.toml",
            "rate_hz = nan\n",
            &["line 1", "field rate_hz", "NaN"],
        ),
        (
            "rate_inf.toml",
            "rate_hz = inf\n",
            &["field rate_hz", "inf"],
        ),
        (
            "alpha_hi.toml",
            "[assist]\nsigma_min = 0.1\nalpha_max = 1.5\n",
            &["line 3", "field assist.alpha_max", "[0, 1]"],
        ),
        (
            "alpha_neg.toml",
            "assist = { alpha_max = -0.1 }\n",
            &["line 1", "field assist.alpha_max"],
        ),
        (
            "alpha_nan.toml",
            "[assist]\nalpha_max = nan\n",
            &["line 2", "field assist.alpha_max"],
        ),
        (
            "sigma.toml",
            "[assist]\nsigma_max = 0.3\nsigma_min = 0.7\n",
            &[
                "line 3",
                "field assist.sigma_min",
                "must not exceed sigma_max",
            ],
        ),
        (
            "speed.toml",
            "[assist]\nspeed_limit = -1.0\n",
            &["line 2", "field assist.speed_limit"],
        ),
        (
            "speed0.toml",
            "[assist]\nspeed_limit = 0.0\n",
            &["field assist.speed_limit"],
        ),
        (
            "window1.toml",
            "[infer.predictor]\nwindow = 1\n",
            &["line 2", "field infer.predictor.window", "got 1"],
        ),
        (
            "window0.toml",
            "[infer]\nmethod = \"spd\"\n\n[infer.predictor]\nwindow = 0\n",
            &["line 5", "field infer.predictor.window"],
        ),
        (
            "eps.toml",
            "[infer.predictor]\nepsilon = 1.0\n",
            &["line 2", "field infer.predictor.epsilon"],
        ),
        (
            "prior.toml",
            "[infer.predictor]\npriors = [1.0, -2.0]\n",
            &["line 2", "field infer.predictor.priors[1]"],
        ),
        (
            "horizon.toml",
            "[infer.predictor.spd]\nhorizon = 0\n",
            &["line 2", "field infer.predictor.spd.horizon"],
        ),
        (
            "dt.toml",
            "[infer.predictor.spd]\ndt = -0.01\n",
            &["line 2", "field infer.predictor.spd.dt"],
        ),
        (
            "method.toml",
            "[infer]\nmethod = \"sddd\"\n",
            &["line 2", "field infer.method", "unknown prediction method"],
        ),
        (
            "queue.toml",
            "queue_depth = 0\n",
            &["line 1", "field queue_depth"],
        ),
        (
            "prio.toml",
            "realtime_priority = 120\n",
            &["line 1", "field realtime_priority"],
        ),
        (
            "budget.toml",
            "[budgets.inference]\nvalue_us = 100.0\npercentile = 150.0\n",
            &["line 1", "field budgets.inference", "percentile"],
        ),
        (
            "goals.toml",
            "[publish]\ngoal_count = 0\n",
            &["line 2", "field publish.goal_count"],
        ),
        (
            "readers.toml",
            "[publish]\nwait_for_readers_s = -1.0\n",
            &["line 2", "field publish.wait_for_readers_s"],
        ),
        (
            "csv.toml",
            "[publish]\nsource = \"csv\"\n",
            &["field publish.csv"],
        ),
        (
            "age.toml",
            "[blend]\nmax_intent_age_us = 0\n",
            &["line 2", "field blend.max_intent_age_us"],
        ),
        (
            "timeout.toml",
            "[actuate]\ncommand_timeout_ms = 0\n",
            &["line 2", "field actuate.command_timeout_ms"],
        ),
        (
            "start.toml",
            "[actuate]\nstart = [0.0, nan, 0.0]\n",
            &["line 2", "field actuate.start"],
        ),
        (
            "prefix.toml",
            "prefix = \"a/b c\"\n",
            &["line 1", "field prefix"],
        ),
    ];
    for (name, text, parts) in cases {
        config_refused(d, name, text, parts);
    }
}

#[test]
fn unknown_keys_and_wrong_types_are_refused_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "top.toml",
            "rate = 50.0\n",
            &["line 1", "unknown field `rate`"],
        ),
        (
            "wait.toml",
            "[wait]\nmod = \"spin\"\n",
            &["line 2", "field wait.mod", "unknown field `mod`"],
        ),
        (
            "pred.toml",
            "[infer.predictor]\nwindw = 10\n",
            &["line 2", "field infer.predictor.windw", "unknown field"],
        ),
        (
            "assist.toml",
            "rate_hz = 50.0\n[assist]\nalpha_mx = 0.5\n",
            &["line 3", "field assist.alpha_mx", "unknown field"],
        ),
        (
            "budget.toml",
            "[budgets.end_to_end]\nvalue = 1.0\n",
            &["line 2", "unknown field `value`"],
        ),
        (
            "table.toml",
            "[asist]\nalpha_max = 0.5\n",
            &["line 1", "unknown field `asist`"],
        ),
        (
            "rate_str.toml",
            "rate_hz = \"fast\"\n",
            &["line 1", "field rate_hz", "invalid type"],
        ),
        (
            "queue_f.toml",
            "queue_depth = 1.5\n",
            &["line 1", "field queue_depth", "invalid type"],
        ),
        (
            "window_neg.toml",
            "[infer.predictor]\nwindow = -3\n",
            &["line 2", "field infer.predictor.window"],
        ),
        (
            "rate_negint.toml",
            "[blend]\nmax_intent_age_us = -5\n",
            &["line 2", "field blend.max_intent_age_us"],
        ),
        (
            "mode.toml",
            "[wait]\nmode = 3\n",
            &["line 2", "field wait.mode"],
        ),
        (
            "mode_v.toml",
            "[wait]\nmode = \"sleepy\"\n",
            &["line 2", "field wait.mode", "unknown variant"],
        ),
        (
            "start2.toml",
            "[actuate]\nstart = [0.0, 0.0]\n",
            &["line 2", "field actuate.start"],
        ),
        (
            "cost.toml",
            "[infer.predictor.memory]\ncost = \"euclid\"\n",
            &["line 2", "field infer.predictor.memory.cost"],
        ),
        (
            "syntax.toml",
            "rate_hz = 50.0\nprefix = \"unclosed\n",
            &["line 2"],
        ),
        (
            "dup.toml",
            "rate_hz = 50.0\nrate_hz = 60.0\n",
            &["line 2", "duplicate key"],
        ),
        ("header.toml", "[assist\nalpha_max = 0.5\n", &["line 1"]),
    ];
    for (name, text, parts) in cases {
        config_refused(d, name, text, parts);
    }
}

#[test]
fn binary_and_truncated_config_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for i in 0..4 {
        let bytes: Vec<u8> = (0..rng.gen_range(1..2048)).map(|_| rng.gen()).collect();
        let name = format!("random{i}.toml");
        let p = write(d, &name, bytes);
        let err = refused(&[
            "run",
            "--config",
            p.to_str().unwrap_or_default(),
            "--print-config",
        ]);
        assert_names(&err, &[&name]);
    }
    let text = std::fs::read_to_string(repo("config/pipeline.toml")).unwrap();
    // Cut inside a value: `mode = "au` leaves a string open.
    let cut = text.find("mode = \"").expect("a wait mode in the example") + 10;
    let line = text[..cut].matches('\n').count() + 1;
    let err = config_refused(d, "cut.toml", &text[..cut], &[&format!("line {line}")]);
    assert!(!err.is_empty());
}

#[test]
fn each_service_refuses_a_bad_config() {
    let dir = tempfile::tempdir().unwrap();
    let p = write(dir.path(), "svc.toml", "[assist]\nalpha_max = 7.0\n");
    let p = p.to_str().unwrap_or_default();
    for role in ["publish", "infer", "blend", "actuate", "run"] {
        let err = refused(&[role, "--config", p]);
        assert_names(&err, &["svc.toml", "line 2", "field assist.alpha_max"]);
    }
    // A valid file made invalid from the command line names the field too.
    let ok = write(dir.path(), "ok.toml", "");
    let err = refused(&[
        "blend",
        "--config",
        ok.to_str().unwrap_or_default(),
        "--rate=-1",
    ]);
    assert_names(&err, &["rate_hz"]);
}

#[test]
fn bad_demonstration_and_point_files_are_refused_by_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = d.join("m.json");
    let out = out.to_str().unwrap_or_default();
    let learn = |name: &str, bytes: &[u8], parts: &[&str]| {
        let p = write(d, name, bytes);
        let err = refused(&[
            "learn",
            "--demos",
            p.to_str().unwrap_or_default(),
            "--out",
            out,
        ]);
        assert_names(&err, &[name]);
        assert_names(&err, parts);
    };
    learn("empty.csv", b"", &["missing header"]);
    learn(
        "nan.csv",
        b"demo,t,x,y\n0,0,1,1\n0,0.1,nan,1\n0,0.2,0,0\n",
        &["line 3", "`x`", "not finite"],
    );
    learn(
        "text.csv",
        b"demo,t,x,y\n0,0,1,1\n0,zero,1,1\n",
        &["line 3", "`t`"],
    );
    learn(
        "utf8.csv",
        b"demo,t,x,y\n0,0,1,1\n0,0.1,\xff\xfe,1\n",
        &["line 3", "field 3 is not UTF-8"],
    );
    learn(
        "short.csv",
        b"demo,t,x,y\n0,0,1,1\n0,0.1,0,0\n",
        &["demonstration 0 has 2 samples"],
    );
    // Found reviewing the loader: finite samples 1e-320 s apart made an infinite velocity, and
    // learning then failed with a message about covariances.
    learn(
        "tinydt.csv",
        b"demo,t,x,y\n0,0,0,0\n0,1e-320,1,1\n0,1,0.5,0.5\n0,2,0,0\n",
        &["line 3", "demonstration 0", "not finite"],
    );
    let demos = std::fs::read(repo("data/default/demos.csv")).unwrap();
    let cut = demos.len() / 2;
    let cut = cut + demos[cut..].iter().position(|&b| b == b',').unwrap_or(0) + 1;
    let line = demos[..cut].iter().filter(|&&b| b == b'\n').count() + 1;
    learn("cut.csv", &demos[..cut], &[&format!("line {line}")]);
    assert!(
        !out.is_empty() && !Path::new(out).exists(),
        "no model may be written"
    );

    // Points and goal files of the publisher.
    let publish = |name: &str, text: &str, which: &str, parts: &[&str]| {
        let p = write(d, name, text);
        let good = write(d, "good.csv", "x,y,z\n0.1,0.2,0.3\n0.1,0.2,0.2\n");
        let (csv, goals) = if which == "csv" {
            (p.clone(), repo("data/default/goals.csv"))
        } else {
            (good, p.clone())
        };
        let prefix = format!("si_test_relpts_{}", std::process::id());
        let err = refused(&[
            "publish",
            "--source",
            "csv",
            "--csv",
            csv.to_str().unwrap_or_default(),
            "--goals",
            goals.to_str().unwrap_or_default(),
            "--prefix",
            &prefix,
            "--quiet",
        ]);
        assert_names(&err, &[name]);
        assert_names(&err, parts);
    };
    publish(
        "p_nan.csv",
        "x,y,z\n1,2,3\n1,inf,3\n",
        "csv",
        &[":3", "column y", "not finite"],
    );
    publish(
        "p_word.csv",
        "1,2,3\n1,two,3\n",
        "csv",
        &[":2", "column y", "not a number"],
    );
    publish(
        "p_hdr.csv",
        "a,b\n1,2\n",
        "csv",
        &[":1", "header must name columns x and y"],
    );
    publish("p_empty.csv", "\n# nothing\n", "csv", &["no points"]);
    publish(
        "g_nan.csv",
        "x,y,z\nnan,0,0\n0,1,0\n",
        "goals",
        &[":2", "column x"],
    );
    publish(
        "g_missing.csv",
        "x,y,z\n1,2\n",
        "goals",
        &[":2", "missing column z"],
    );
}
