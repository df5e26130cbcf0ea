//! `shared-intent run` end to end over real shared memory: every pose seq yields a command,
//! the prediction follows a change of goal, shutdown leaves nothing behind, and two
//! pipelines with different prefixes run side by side.

use crate::common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use common::*;
use ipc_types::command_flags;

const A: [f64; 3] = [0.3, 0.1, 0.0];
const B: [f64; 3] = [-0.3, 0.1, 0.0];

struct Scene {
    dir: tempfile::TempDir,
    rows: usize,
    turn_at: usize,
}

impl Scene {
    /// A hand starting between the goals, heading for A, turning to B after `turn_at` rows;
    /// still moving at the end (a resting hand leaves the goals tied).
    fn new(rows: usize, turn_at: usize) -> Self {
        let dir = tmp();
        write_path(
            &p(dir.path(), "poses.csv"),
            [0.0, -0.3, 0.0],
            A,
            B,
            turn_at,
            rows,
            0.004,
        );
        write_goals(&p(dir.path(), "goals.csv"), &[A, B]);
        write_linear_model(&p(dir.path(), "model.json"));
        Self { dir, rows, turn_at }
    }

    fn path(&self, name: &str) -> std::path::PathBuf {
        p(self.dir.path(), name)
    }

    /// A config logging the actuator's commands.
    fn config(&self, prefix: &str, rate: f64) -> std::path::PathBuf {
        let c = self.path(&format!("{prefix}.toml"));
        let log = self.path(&format!("{prefix}.log.csv"));
        std::fs::write(
            &c,
            format!(
                "prefix = \"{prefix}\"\nrate_hz = {rate}\n[actuate]\nlog = \"{}\"\n",
                log.display()
            ),
        )
        .expect("config");
        c
    }

    fn run_cmd(&self, prefix: &str, rate: f64) -> Command {
        let mut c = Command::new(EXE);
        c.args(["run", "--json", "--method", "sdd", "--duration"])
            .arg(format!("{}", self.rows as f64 / rate))
            .arg("--config")
            .arg(self.config(prefix, rate))
            .arg("--csv")
            .arg(self.path("poses.csv"))
            .arg("--goal-file")
            .arg(self.path("goals.csv"))
            .arg("--model")
            .arg(self.path("model.json"))
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        c
    }
}

fn assert_no_resources(prefix: &str) {
    let left = left_behind(prefix);
    assert!(left.is_empty(), "left behind: {left:?}");
}

fn check_every_pose_answered(log: &Path, poses: u64) {
    let rows: Vec<_> = read_log(log)
        .into_iter()
        .filter(|r| r.1 & command_flags::SAFE_STOP == 0)
        .collect();
    let seqs: Vec<u64> = rows.iter().map(|r| r.0).collect();
    assert_eq!(
        seqs,
        (0..poses).collect::<Vec<_>>(),
        "one command per pose, in order"
    );
}

#[test]
fn every_pose_yields_a_command_and_the_prediction_follows() {
    let _pipeline = common::pipeline_lock();
    let scene = Scene::new(300, 120);
    let prefix = unique_prefix("run");
    let out = scene.run_cmd(&prefix, 100.0).output().expect("run");
    let j = json_of(&out);
    assert_eq!(j["poses_published"], 300);
    assert_eq!(j["commands_received"], 300);
    assert_eq!(j["lost"], 0);
    assert_eq!(j["out_of_order"], 0);
    for stage in [
        "end_to_end",
        "inference",
        "pose_to_infer",
        "infer_to_blend",
        "blend_to_actuate",
    ] {
        assert!(
            j["latency_us"][stage]["p50"].as_f64().is_some(),
            "{stage}: {j}"
        );
        assert!(j["budget_misses"][stage].as_u64().is_some(), "{stage}");
    }
    let log = scene.path(&format!("{prefix}.log.csv"));
    check_every_pose_answered(&log, 300);
    let rows: Vec<_> = read_log(&log)
        .into_iter()
        .filter(|r| r.1 & command_flags::SAFE_STOP == 0)
        .collect();
    // A command passed through stale (its intent came too late, as on a loaded machine)
    // carries no prediction: only the answered ones score the predictor.
    let named = |range: std::ops::Range<usize>, goal: i64| {
        let answered: Vec<_> = rows[range]
            .iter()
            .filter(|r| r.1 & command_flags::INTENT_STALE == 0)
            .collect();
        assert!(
            answered.len() >= 10,
            "too few answered commands: {answered:?}"
        );
        answered.iter().filter(|r| r.2 == goal).count() as f64 / answered.len() as f64
    };
    // Heading for A (id 0) before the turn, B (id 1) well after it.
    let ids: Vec<i64> = rows.iter().map(|r| r.2).collect();
    assert!(
        named(30..scene.turn_at, 0) > 0.9,
        "A before the turn: {ids:?}"
    );
    assert!(
        // Near the end the hand slows into B and the goals tie; the approach is asserted.
        named(scene.turn_at + 60..260, 1) > 0.9,
        "B after the turn: {ids:?}"
    );
    assert_no_resources(&prefix);
}

#[test]
fn two_pipelines_run_side_by_side() {
    let _pipeline = common::pipeline_lock();
    let scene = Scene::new(250, 100);
    let (pa, pb) = (unique_prefix("left"), unique_prefix("right"));
    let a = scene.run_cmd(&pa, 100.0).spawn().expect("run a");
    // A different rate, so the pose counts differ if the pipelines ever mixed.
    let b = scene.run_cmd(&pb, 125.0).spawn().expect("run b");
    let (ja, jb) = (
        json_of(&a.wait_with_output().expect("a")),
        json_of(&b.wait_with_output().expect("b")),
    );
    for (j, prefix) in [(&ja, &pa), (&jb, &pb)] {
        assert_eq!(j["poses_published"], 250, "{prefix}");
        assert_eq!(j["commands_received"], 250, "{prefix}: {j}");
        assert_eq!(j["lost"], 0);
        assert_eq!(j["out_of_order"], 0);
        check_every_pose_answered(&scene.path(&format!("{prefix}.log.csv")), 250);
        assert_no_resources(prefix);
    }
}

#[test]
fn ctrl_c_stops_cleanly_with_a_report() {
    let _pipeline = common::pipeline_lock();
    let scene = Scene::new(5000, 4000);
    let prefix = unique_prefix("ctrlc");
    let child = scene.run_cmd(&prefix, 100.0).spawn().expect("run");
    // 2.5 s at 100 Hz is ~240 poses after start-up; the check needs more than 20 (over 10×
    // margin) and fewer than all 5000 (50 s).
    std::thread::sleep(Duration::from_millis(2500));
    // SAFETY: signalling our own child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let j = json_of(&child.wait_with_output().expect("run"));
    let published = j["poses_published"].as_u64().expect("count");
    assert!(published > 20 && published < 5000, "{published}");
    assert_eq!(j["commands_received"].as_u64(), Some(published));
    assert_eq!(j["lost"], 0);
    assert_no_resources(&prefix);
}

#[test]
fn every_wait_mode_answers_every_pose() {
    let _pipeline = common::pipeline_lock();
    for mode in ["auto", "event", "hybrid", "spin"] {
        let prefix = unique_prefix(mode);
        let out = Command::new(EXE)
            .args([
                "run",
                "--json",
                "--rate",
                "200",
                "--duration",
                "1.5",
                "--goals",
                "3",
            ])
            .args(["--wait", mode, "--prefix", &prefix])
            .stdout(Stdio::piped())
            .output()
            .expect("run");
        let j = json_of(&out);
        assert_eq!(j["wait"], mode);
        let settled = j["scheduling"].as_object().expect("scheduling per service");
        assert_eq!(settled.len(), 4, "{mode}: {settled:?}");
        for (role, how) in settled {
            let how = how.as_str().expect("text");
            // Where real-time priority is granted, the real-time hybrid with every stage
            // above the stages it feeds; else events.
            let expected = match mode {
                "auto" => {
                    how == format!("hybrid, SCHED_FIFO {}", common::auto_priority(role))
                        || how.starts_with("event (auto: ")
                }
                _ => how == mode,
            };
            assert!(expected, "{mode}: {role} settled on {how:?}");
        }
        assert_eq!(j["poses_published"], 300, "{mode}");
        assert_eq!(j["commands_received"], 300, "{mode}: {j}");
        assert_eq!(j["out_of_order"], 0, "{mode}");
        assert_no_resources(&prefix);
    }
}

#[test]
fn a_hand_driven_through_an_obstacle_moves_the_robot_round_it_not_into_it() {
    let _pipeline = common::pipeline_lock();
    // The hand heads straight for A; 10 cm along its path stands a 3 cm sphere.
    let scene = Scene::new(200, 200);
    let prefix = unique_prefix("obst");
    let center = [0.06, -0.22, 0.0];
    let config = scene.path("obstacle.toml");
    let log = scene.path("obstacle.log.csv");
    std::fs::write(
        &config,
        format!(
            "prefix = \"{prefix}\"\nrate_hz = 100\n[actuate]\nlog = \"{}\"\nstart = [0.0, -0.3, 0.0]\n\
             [obstacles]\nspheres = [{{ center = [0.06, -0.22, 0.0], radius = 0.03 }}]\nmargin = 0.02\n",
            log.display()
        ),
    )
    .expect("config");
    let out = Command::new(EXE)
        .args(["run", "--json", "--duration", "2", "--config"])
        .arg(&config)
        .arg("--csv")
        .arg(scene.path("poses.csv"))
        .arg("--goal-file")
        .arg(scene.path("goals.csv"))
        .arg("--model")
        .arg(scene.path("model.json"))
        .stderr(Stdio::inherit())
        .output()
        .expect("run");
    let j = json_of(&out);
    let held = j["robot"]["obstacle_held_commands"].as_u64().unwrap_or(0);
    assert!(held > 0, "the fixture never acted: {}", j["robot"]);
    let text = std::fs::read_to_string(&log).expect("command log");
    let mut rows = 0;
    for line in text.lines().skip(1) {
        let f: Vec<f64> = line
            .split(',')
            .skip(15)
            .map(|v| v.parse().expect("a number"))
            .collect();
        let d =
            ((f[0] - center[0]).powi(2) + (f[1] - center[1]).powi(2) + (f[2] - center[2]).powi(2))
                .sqrt();
        // Never into the sphere; at most a step into its 2 cm margin.
        assert!(
            d > 0.03 + 0.015,
            "the robot came {d} m from the centre: {line}"
        );
        rows += 1;
    }
    assert!(rows > 100, "{rows} commands logged");
    assert_no_resources(&prefix);
}
