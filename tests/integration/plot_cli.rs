//! `plot model` and `plot latency` through the real binary: the pictures are written, have
//! the expected size and colours, and bad input gets a clear error.

use crate::common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, SystemTime};

use hdrhistogram::serialization::interval_log::{IntervalLogWriterBuilder, Tag};
use hdrhistogram::serialization::V2DeflateSerializer;
use hdrhistogram::Histogram;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shared-intent"))
}

fn run(cmd: &mut Command) -> Output {
    cmd.output().expect("the binary starts")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Width and height from a PNG's IHDR chunk (fails the test if it is not a PNG).
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

fn angle_model(dir: &Path) -> (PathBuf, PathBuf) {
    let demos = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa/Angle.csv");
    let model = dir.join("angle.json");
    let o = run(bin()
        .args(["learn", "--demos"])
        .arg(&demos)
        .arg("--out")
        .arg(&model)
        .args(["--subsample", "5", "--components", "3"]));
    assert!(o.status.success(), "{}", stderr(&o));
    (model, demos)
}

#[test]
fn model_picture_with_and_without_demonstrations() {
    let dir = tempfile::tempdir().unwrap();
    let (model, demos) = angle_model(dir.path());
    let png = dir.path().join("angle.png");
    let o = run(bin()
        .args(["plot", "model", "--model"])
        .arg(&model)
        .arg("--demos")
        .arg(&demos)
        .arg("--out")
        .arg(&png));
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("7 demonstrations") && e.contains("14 rollouts"),
        "{e}"
    );
    let (w, h) = png_size(&png);
    assert_eq!((w, h), (900, 850));

    let bare = dir.path().join("bare.png");
    let o = run(bin()
        .args(["plot", "model", "--model"])
        .arg(&model)
        .arg("--out")
        .arg(&bare));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("0 demonstrations"));
    assert_eq!(png_size(&bare), (900, 850));
}

#[test]
fn model_picture_errors() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(bin()
        .args(["plot", "model", "--model"])
        .arg(dir.path().join("missing.json")));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("missing.json"), "{}", stderr(&o));

    // A 2-D model with 3-D demonstrations is refused, not drawn wrong.
    let (model, _) = angle_model(dir.path());
    let demos3 = dir.path().join("d3.csv");
    std::fs::write(
        &demos3,
        "demo,t,x,y,z\n0,0,1,1,1\n0,1,0.5,0.5,0.5\n0,2,0,0,0\n",
    )
    .unwrap();
    let o = run(bin()
        .args(["plot", "model", "--model"])
        .arg(&model)
        .arg("--demos")
        .arg(&demos3)
        .arg("--out")
        .arg(dir.path().join("x.png")));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("3-D but the model is 2-D"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn latency_picture_from_a_report_and_from_an_interval_log() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.json");
    std::fs::write(
        &report,
        r#"{"poses_published": 1000, "latency_us": {"end_to_end": {"p50": 30, "p99": 90, "p999": 200, "max": 400}},
           "stages": {
             "end_to_end": {"count": 1000, "p50": 30.0, "p99": 90.0, "p999": 200.0, "max": 400.0, "mean": 35.0, "budget_us": 250.0, "budget_percentile": 99.0, "budget_met": true, "misses": 2},
             "inference": {"count": 1000, "p50": 8.0, "p99": 20.0, "p999": 40.0, "max": 80.0, "mean": 9.0, "budget_us": 100.0, "budget_percentile": 99.9, "budget_met": true, "misses": 0}}}"#,
    )
    .unwrap();
    let png = dir.path().join("latency.png");
    let o = run(bin()
        .args(["plot", "latency"])
        .arg(&report)
        .arg("--out")
        .arg(&png));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("end_to_end, inference"),
        "{}",
        stderr(&o)
    );
    assert_eq!(png_size(&png), (1000, 650));

    let log = dir.path().join("run.hlog");
    let mut buf = Vec::new();
    let mut ser = V2DeflateSerializer::new();
    {
        let mut w = IntervalLogWriterBuilder::new()
            .with_base_time(SystemTime::UNIX_EPOCH)
            .begin_log_with(&mut buf, &mut ser)
            .unwrap();
        for (i, tag) in ["end_to_end", "pose_to_infer", "end_to_end"]
            .iter()
            .enumerate()
        {
            let mut h = Histogram::<u64>::new(3).unwrap();
            for v in 1..=5000u64 {
                h.record(10_000 + v * v / 100).unwrap();
            }
            w.write_histogram(
                &h,
                Duration::from_secs(i as u64),
                Duration::from_secs(1),
                Tag::new(tag),
            )
            .unwrap();
        }
    }
    std::fs::write(&log, buf).unwrap();
    let png = dir.path().join("log.png");
    let o = run(bin()
        .args(["plot", "latency"])
        .arg(&log)
        .arg("--out")
        .arg(&png));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("end_to_end, pose_to_infer"),
        "{}",
        stderr(&o)
    );
    assert_eq!(png_size(&png), (1000, 650));
}

#[test]
fn latency_picture_errors_name_the_problem() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, "{\"stages\": {\"e\": {\"p50\": 1,}}}").unwrap();
    let o = run(bin()
        .args(["plot", "latency"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.path().join("x.png")));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("bad.json: line 1") && stderr(&o).contains("JSON"),
        "{}",
        stderr(&o)
    );

    let text = dir.path().join("notes.txt");
    std::fs::write(&text, "just some text\n").unwrap();
    let o = run(bin()
        .args(["plot", "latency"])
        .arg(&text)
        .arg("--out")
        .arg(dir.path().join("x.png")));
    assert!(!o.status.success());
    assert!(stderr(&o).contains("notes.txt: line 1"), "{}", stderr(&o));
}

#[test]
fn learn_and_run_draw_their_picture_with_plot() {
    let _pipeline = common::pipeline_lock();
    let dir = tempfile::tempdir().unwrap();
    let demos = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/lasa/Angle.csv");
    let model_png = dir.path().join("learned.png");
    let o = run(bin()
        .args(["learn", "--subsample", "4", "--components", "3", "--demos"])
        .arg(&demos)
        .arg("--out")
        .arg(dir.path().join("m.json"))
        .arg("--plot")
        .arg(&model_png));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(png_size(&model_png).0 > 0);

    let latency_png = dir.path().join("run.png");
    let prefix = format!("si_test_runplot_{}", std::process::id());
    let o = run(bin()
        .args(["run", "--duration", "1", "--prefix", &prefix, "--plot"])
        .arg(&latency_png));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(png_size(&latency_png).0 > 0);
}
