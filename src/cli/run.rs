//! `shared-intent run`: the whole pipeline, the main job.

use std::path::PathBuf;

use anyhow::Context;

use super::pipeline_args::PipelineArgs;
use crate::runtime::StopToken;
use crate::services::config::{RobotKind, SourceKind, WorkspaceConfig};
use crate::services::orchestrate;

/// Arguments of `shared-intent run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Seconds to run (Ctrl-C stops earlier) [default: 10].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Number of goals in the generated scene [default: 2, the two-bins scene].
    #[arg(long, value_name = "N")]
    pub goals: Option<usize>,
    /// Predictor [default: likelihood, the one the closed-loop study chose].
    #[arg(long, value_parser = super::pipeline_args::method_parser())]
    pub method: Option<String>,
    /// Model file for infer [default: the embedded default model].
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Keep learning the user while running: infer refits the model (the one above is the
    /// cold start) from the approaches it sees and swaps in each model that passes the
    /// stability check (`[infer] adapt = true`; settings in `[infer.adaptation]`).
    #[arg(long)]
    pub adapt: bool,
    /// Replay this CSV of positions instead of the simulated user.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Goal file (x,y[,z] per goal) instead of the generated scene.
    #[arg(long, value_name = "FILE")]
    pub goal_file: Option<PathBuf>,
    /// Print the combined report as one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also draw each stage's latency percentiles of this run to this PNG.
    #[arg(long, value_name = "FILE.png")]
    pub plot: Option<PathBuf>,
    /// Print the effective configuration (TOML, every field) and exit.
    #[arg(long)]
    pub print_config: bool,
    /// Take hand poses and goals from ROS 2 (the bridge) instead of the publisher, and
    /// answer over ROS 2; runs until Ctrl-C unless --duration is given.
    #[arg(long)]
    pub ros2: bool,
    #[command(flatten)]
    pub ros2_flags: super::pipeline_args::Ros2Flags,
    /// Run one side of a two-host pipeline joined over Zenoh: `operator` (publish + bridge)
    /// or `robot` (bridge + infer, blend, actuate; runs for --duration). Needs the `zenoh`
    /// feature; the bridge's settings are the config's `[bridge]` section.
    #[arg(long, value_enum)]
    pub side: Option<crate::services::bridge_config::Side>,
    /// Also serve the run live to the Foxglove app (`shared-intent view` beside the
    /// pipeline; feature `view`): connect the app to ws://localhost:8765. The default
    /// --duration becomes 120 s, time to connect and watch.
    #[arg(long)]
    pub view: bool,
    #[command(flatten)]
    pub view_flags: super::view::ViewFlags,
}

/// How long `run` lasts without --duration, and with --view.
const DEFAULT_DURATION_S: f64 = 10.0;
const DEFAULT_VIEW_DURATION_S: f64 = 120.0;

pub fn run(args: RunArgs) -> anyhow::Result<()> {
    let stop = StopToken::on_signals()?;
    let mut cfg = args.pipeline.load()?;
    if args.ros2 {
        anyhow::ensure!(
            args.side.is_none(),
            "--ros2 and --side are two different pipelines: choose one"
        );
        return run_ros2(&args, cfg, &stop);
    }
    anyhow::ensure!(
        !args.ros2_flags.any(),
        "--domain-id, --namespace, --localhost-only, --frame-id and --hand-twist need --ros2"
    );
    if args.view {
        anyhow::ensure!(
            cfg!(feature = "view"),
            "--view needs the Foxglove view, which this binary was built without: rebuild with `cargo build --release --features view`"
        );
        anyhow::ensure!(
            args.side.is_none(),
            "--view serves the whole pipeline of this host; it does not go with --side"
        );
    }
    let duration = args.duration.unwrap_or(if args.view {
        DEFAULT_VIEW_DURATION_S
    } else {
        DEFAULT_DURATION_S
    });
    anyhow::ensure!(
        duration.is_finite() && duration > 0.0,
        "--duration must be positive, got {duration}"
    );
    cfg.publish.poses = (duration * cfg.rate_hz).round().max(1.0) as u64;
    if cfg.publish.wait_for_readers_s <= 0.0 {
        cfg.publish.wait_for_readers_s = 20.0;
    }
    if let Some(n) = args.goals {
        cfg.publish.goal_count = n;
    }
    if let Some(m) = &args.method {
        cfg.infer.method = m.clone();
    }
    if let Some(m) = &args.model {
        cfg.infer.model = Some(m.clone());
    }
    if args.adapt {
        cfg.infer.adapt = true;
    }
    if let Some(c) = &args.csv {
        cfg.publish.source = SourceKind::Csv;
        cfg.publish.csv = Some(c.clone());
    }
    if let Some(g) = &args.goal_file {
        cfg.publish.goals = Some(g.clone());
    }
    if let Some(side) = args.side {
        anyhow::ensure!(
            cfg!(feature = "zenoh"),
            "--side needs the bridge, which this binary was built without (cargo feature zenoh)"
        );
        cfg.bridge.side = side;
        if side == crate::services::bridge_config::Side::Operator {
            // The readers publish waits for (infer, blend, actuate) are on the other host; the
            // bridge re-announces the goal set to a robot side that connects later.
            cfg.publish.wait_for_readers_s = 0.0;
        }
    }
    if cfg.actuate.robot == RobotKind::Panda {
        if cfg.publish.source == SourceKind::Sim && cfg.actuate.start == [0.0; 3] {
            // The simulated user's hand starts at the first cube: the arm starts there too,
            // its home pose in the middle of the scene, so that the scene lies in its reach.
            cfg.actuate.start = crate::services::sim_source::FIRST_POSITION;
            if cfg.actuate.arm_centre.is_none() && cfg.publish.goals.is_none() {
                cfg.actuate.arm_centre = Some(crate::services::sim_source::scene_centre(
                    cfg.publish.goal_count,
                ));
            }
        }
        let centre = cfg.actuate.arm_centre.unwrap_or(cfg.actuate.start);
        cfg.actuate
            .workspace
            .get_or_insert_with(|| WorkspaceConfig::arm_reach(centre, cfg.actuate.arm_yaw));
    }
    cfg.validate().context("invalid pipeline configuration")?;
    if args.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    let mut view = if args.view {
        Some(ViewChild::start(&cfg, &args.view_flags, &stop)?)
    } else {
        None
    };
    let summary = match args.side {
        None => {
            let summary = orchestrate::run(&cfg, &stop);
            if let Some(v) = view.take() {
                // Stopped either way. A view that failed (its address taken) stopped the
                // pipeline early: its failure is the one to report.
                v.stop()?;
                summary?
            } else {
                summary?
            }
        }
        Some(side) => {
            use crate::services::bridge_config::Side;
            let part = match side {
                Side::Operator => orchestrate::Part::Operator,
                Side::Robot => orchestrate::Part::Robot,
            };
            let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
            let d = std::time::Duration::from_secs_f64(duration);
            orchestrate::run_part(&cfg, &exe, &stop, part, Some(d))?
        }
    };
    if let Some(png) = &args.plot {
        let json = serde_json::to_vec(&summary).context("serialising the report")?;
        let curves = crate::plot::latency_input::report_curves(&json, png)?;
        let title = format!(
            "run at {} Hz, wait {}",
            cfg.rate_hz,
            format!("{:?}", cfg.wait.mode).to_lowercase()
        );
        crate::plot::latency::plot_latency(
            &curves,
            crate::plot::latency_input::LatencySource::Report,
            &title,
            png,
        )
        .with_context(|| format!("drawing {}", png.display()))?;
        eprintln!("wrote {}", png.display());
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&summary).context("serialising the report")?
        );
    } else if args.side == Some(crate::services::bridge_config::Side::Operator) {
        // The commands are executed (and counted) on the robot side; the operator side has
        // the poses it sent and what came back (the bridge's link line on stderr).
        println!(
            "operator side: {} poses published at {} Hz in {:.1} s; the robot side executes and \
             counts the commands; those that came back, and the intents, are on this host's \
             pipeline `{}` (watch them with `shared-intent monitor --prefix {}`)",
            summary.poses_published, cfg.rate_hz, summary.seconds, cfg.prefix, cfg.prefix
        );
    } else {
        print!("{}", summary.text());
    }
    Ok(())
}

/// `shared-intent view` beside the pipeline, as a child of `run`. A view that fails (its
/// address taken) stops the run at once rather than after the whole --duration.
struct ViewChild {
    pid: u32,
    stopping: std::sync::Arc<std::sync::atomic::AtomicBool>,
    watcher: std::thread::JoinHandle<std::io::Result<std::process::ExitStatus>>,
}

impl ViewChild {
    fn start(
        cfg: &crate::services::PipelineConfig,
        flags: &super::view::ViewFlags,
        stop: &StopToken,
    ) -> anyhow::Result<Self> {
        use std::os::unix::process::CommandExt;
        use std::sync::atomic::{AtomicBool, Ordering};
        // Checked here too so a bad address fails before the pipeline starts (the view
        // itself gives the warning for a non-loopback one).
        flags.validate()?;
        let exe = std::env::current_exe().context("cannot locate the shared-intent binary")?;
        let mut child = std::process::Command::new(exe)
            .arg("view")
            .args(["--prefix", &cfg.prefix, "--listen", &flags.listen])
            .arg("--view-rate")
            .arg(flags.view_rate.to_string())
            .arg("--path-seconds")
            .arg(flags.path_seconds.to_string())
            .args(super::view::PictureArgs::of_config(cfg))
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            // Own process group, as the services: a Ctrl-C reaches `run`, which stops the
            // view after the pipeline.
            .process_group(0)
            .spawn()
            .context("cannot start the view")?;
        let pid = child.id();
        let stopping = std::sync::Arc::new(AtomicBool::new(false));
        let (asked, stop) = (stopping.clone(), stop.clone());
        let watcher = std::thread::spawn(move || loop {
            if let Some(status) = child.try_wait()? {
                if !asked.load(Ordering::SeqCst) {
                    stop.request();
                }
                return Ok(status);
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        });
        Ok(Self {
            pid,
            stopping,
            watcher,
        })
    }

    /// SIGTERM and wait; an error if the view had failed.
    fn stop(self) -> anyhow::Result<()> {
        use std::os::unix::process::ExitStatusExt;
        self.stopping
            .store(true, std::sync::atomic::Ordering::SeqCst);
        if !self.watcher.is_finished() {
            // SAFETY: kill has no memory effects. The pid is our child's: the watcher has
            // not reaped it (it ends right after reaping), unless it exited in the instant
            // since, when the pid is free and, being just freed, not yet reused.
            unsafe { libc::kill(self.pid as libc::pid_t, libc::SIGTERM) };
        }
        let status = self
            .watcher
            .join()
            .map_err(|_| anyhow::anyhow!("the view's watcher panicked"))?
            .context("waiting for the view")?;
        // Stopped by our SIGTERM is a clean end too.
        anyhow::ensure!(
            status.success() || status.signal() == Some(libc::SIGTERM),
            "the view failed ({status})"
        );
        Ok(())
    }
}

/// `run --ros2`: the pipeline with the bridge as its input device (see `ros2::pipeline`).
#[cfg(feature = "ros2")]
fn run_ros2(
    args: &RunArgs,
    mut cfg: crate::services::PipelineConfig,
    stop: &crate::runtime::StopToken,
) -> anyhow::Result<()> {
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    if let Some(m) = &args.method {
        cfg.infer.method = m.clone();
    }
    if let Some(m) = &args.model {
        cfg.infer.model = Some(m.clone());
    }
    if args.adapt {
        cfg.infer.adapt = true;
    }
    args.ros2_flags.apply(&mut cfg)?;
    if args.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    let (bridge, others) = crate::ros2::pipeline::run(&cfg, args.duration, stop)?;
    if args.json {
        let all: Vec<_> = std::iter::once(&bridge).chain(&others).collect();
        println!("{}", serde_json::to_string(&all)?);
    } else {
        for r in std::iter::once(&bridge).chain(&others) {
            eprint!("{}", r.table());
        }
    }
    if let Some(note) = super::ros2::nothing_arrived(&cfg.ros2, &bridge) {
        eprintln!("{note}");
    }
    Ok(())
}

#[cfg(not(feature = "ros2"))]
fn run_ros2(
    _args: &RunArgs,
    _cfg: crate::services::PipelineConfig,
    _stop: &crate::runtime::StopToken,
) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the ROS 2 bridge: rebuild with `cargo build --release --features ros2`"
    )
}
