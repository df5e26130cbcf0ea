//! `shared-intent view`: the pipeline live in the Foxglove app. Reads the topics of the
//! pipeline `--prefix` read-only and serves them over the Foxglove WebSocket protocol
//! (feature `view`; `docs/foxglove.md` says what each channel shows).

use std::net::{SocketAddr, ToSocketAddrs};

use ipc_types::DEFAULT_PREFIX;

/// The view's own flags, shared by `view` and `run --view`.
#[derive(Debug, Clone, clap::Args)]
pub struct ViewFlags {
    /// Address to serve on. Anything but a loopback address lets other machines watch the
    /// pipeline (the protocol has no authentication): only when asked, and said loudly.
    #[arg(long, value_name = "ADDR", default_value = "127.0.0.1:8765")]
    pub listen: String,
    /// Frames per second sent to the clients (not one per message).
    #[arg(long = "view-rate", value_name = "HZ", default_value_t = 30.0)]
    pub view_rate: f64,
    /// Seconds of the hand's and the robot's path drawn.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub path_seconds: f64,
}

/// What the pictures need to know of the watched pipeline's configuration, shared by `view`
/// and `log --mcap` (which draws the same pictures into its recording).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct PictureArgs {
    /// The actuator's command timeout of the pipeline watched: a longer silence of its
    /// commands is counted as a safe stop [default: the default config's].
    #[arg(long, value_name = "MS")]
    pub command_timeout_ms: Option<u64>,
    /// The model the watched infer runs, for the field on `/field` [default: the embedded
    /// default model].
    #[arg(long, value_name = "FILE")]
    pub model: Option<std::path::PathBuf>,
    /// The watched pipeline's `assist.speed_limit`, which bounds the field as it bounds the
    /// plan, m/s [default: the default config's].
    #[arg(long, value_name = "M/S")]
    pub speed_limit: Option<f64>,
    /// Where the watched arm's home pose puts the hand (`[actuate] arm_centre`, else
    /// `start`), X,Y,Z in metres: places the arm's links as actuate places its arm
    /// [default: found from the first joint state and robot state of one command].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_point)]
    pub arm_centre: Option<Point>,
    /// The watched arm's base turn about z (`[actuate] arm_yaw`), rad [default: the
    /// default config's, π/2].
    #[arg(long, value_name = "RAD", allow_negative_numbers = true)]
    pub arm_yaw: Option<f64>,
    /// An obstacle of the watched pipeline's config (`[obstacles] spheres`), X,Y,Z,R in
    /// metres; repeatable. Drawn until a set arrives on `PREFIX/obstacles` [default: none].
    #[arg(long = "obstacle", value_name = "X,Y,Z,R", value_parser = parse_sphere, allow_hyphen_values = true)]
    pub obstacles: Vec<([f64; 3], f64)>,
}

/// `X,Y,Z,R`: a centre and a positive radius.
pub fn parse_sphere(s: &str) -> Result<([f64; 3], f64), String> {
    let (centre, radius) = s
        .rsplit_once(',')
        .ok_or_else(|| format!("{s:?} is not X,Y,Z,R (four numbers)"))?;
    let c = parse_point(centre).map_err(|e| format!("{s:?}: the centre {e}"))?;
    let r = radius
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|r| r.is_finite() && *r > 0.0)
        .ok_or_else(|| format!("{s:?}: the radius {radius:?} is not a positive number"))?;
    Ok((c.0, r))
}

/// A point given as X,Y,Z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Point(pub [f64; 3]);

/// `X,Y,Z`, three finite numbers.
pub fn parse_point(s: &str) -> Result<Point, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("{s:?} is not X,Y,Z (three numbers)"));
    }
    let mut p = [0.0; 3];
    for (k, part) in parts.iter().enumerate() {
        p[k] = part
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("{part:?} in {s:?} is not a finite number"))?;
    }
    Ok(Point(p))
}

/// The pictures' settings, checked.
#[cfg(feature = "view")]
pub struct Picture {
    pub command_timeout_ms: u64,
    pub field: (crate::behavior::Gmr, f64),
    pub arm: crate::services::view::painter::ArmOptions,
    pub obstacles: Vec<([f64; 3], f64)>,
}

impl PictureArgs {
    /// Whether any was given (a binary without the view refuses them, rather than ignore).
    pub fn any(&self) -> bool {
        self.command_timeout_ms.is_some()
            || self.model.is_some()
            || self.speed_limit.is_some()
            || self.arm_centre.is_some()
            || !self.obstacles.is_empty()
            || self.arm_yaw.is_some()
    }

    /// The settings, defaults filled in from the default config; the model loaded.
    #[cfg(feature = "view")]
    pub fn resolve(&self) -> anyhow::Result<Picture> {
        use anyhow::Context;

        use crate::services::PipelineConfig;
        let defaults = PipelineConfig::default();
        let command_timeout_ms = self
            .command_timeout_ms
            .unwrap_or(defaults.actuate.command_timeout_ms);
        anyhow::ensure!(
            command_timeout_ms > 0,
            "--command-timeout-ms must be positive"
        );
        let model = match &self.model {
            Some(p) => crate::behavior::Model::load(p)
                .with_context(|| format!("loading the model {}", p.display()))?,
            None => crate::services::defaults::model()?,
        };
        let speed_limit = self.speed_limit.unwrap_or(defaults.assist.speed_limit);
        anyhow::ensure!(
            speed_limit.is_finite() && speed_limit > 0.0,
            "--speed-limit must be positive, got {speed_limit}"
        );
        let yaw = self.arm_yaw.unwrap_or(defaults.actuate.arm_yaw);
        anyhow::ensure!(yaw.is_finite(), "--arm-yaw must be finite, got {yaw}");
        Ok(Picture {
            command_timeout_ms,
            obstacles: self.obstacles.clone(),
            field: (model.gmr().clone(), speed_limit),
            arm: crate::services::view::painter::ArmOptions {
                centre: self.arm_centre.map(|p| p.0),
                yaw,
            },
        })
    }

    /// The flags that say `cfg`'s settings to a `view` or `log` child.
    pub fn of_config(cfg: &crate::services::PipelineConfig) -> Vec<std::ffi::OsString> {
        let mut a: Vec<std::ffi::OsString> = vec![
            "--command-timeout-ms".into(),
            cfg.actuate.command_timeout_ms.to_string().into(),
            "--speed-limit".into(),
            cfg.assist.speed_limit.to_string().into(),
            // `=`: a negative yaw is not taken for a flag.
            format!("--arm-yaw={}", cfg.actuate.arm_yaw).into(),
        ];
        if cfg.actuate.robot == crate::services::config::RobotKind::Panda {
            let c = cfg.actuate.arm_centre.unwrap_or(cfg.actuate.start);
            a.push("--arm-centre".into());
            a.push(format!("{},{},{}", c[0], c[1], c[2]).into());
        }
        if let Some(m) = &cfg.infer.model {
            a.push("--model".into());
            a.push(m.clone().into_os_string());
        }
        for s in &cfg.obstacles.spheres {
            let [x, y, z] = s.center;
            a.push(format!("--obstacle={x},{y},{z},{}", s.radius).into());
        }
        a
    }
}

/// Arguments of `shared-intent view`.
#[derive(Debug, clap::Args)]
pub struct ViewArgs {
    /// Service-name prefix of the pipeline to watch.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    pub prefix: String,
    #[command(flatten)]
    pub flags: ViewFlags,
    #[command(flatten)]
    pub picture: PictureArgs,
    /// Stop after this many seconds [default: until Ctrl-C].
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
}

/// The address to serve on, and the warning to print when it is not a loopback address.
pub fn listen_addr(listen: &str) -> anyhow::Result<(SocketAddr, Option<String>)> {
    let addr = listen
        .to_socket_addrs()
        .map_err(|e| anyhow::anyhow!("--listen {listen:?}: not HOST:PORT ({e})"))?
        .next()
        .ok_or_else(|| anyhow::anyhow!("--listen {listen:?}: resolves to no address"))?;
    let warning = (!addr.ip().is_loopback()).then(|| {
        format!(
            "WARNING: the Foxglove view listens on {addr}, NOT a loopback address: anyone who \
             can reach this machine on port {} can watch the pipeline (the Foxglove WebSocket \
             protocol has no authentication and this server no TLS). Use --listen \
             127.0.0.1:{} to keep it on this machine.",
            addr.port(),
            addr.port()
        )
    });
    Ok((addr, warning))
}

impl ViewFlags {
    /// Checks the flags; returns the address and prints the warning for a non-loopback one.
    pub fn check(&self) -> anyhow::Result<SocketAddr> {
        let (addr, warning) = self.validate()?;
        if let Some(w) = warning {
            eprintln!("{w}");
        }
        Ok(addr)
    }

    /// Checks the flags; returns the address and the warning to give for it, if any.
    pub fn validate(&self) -> anyhow::Result<(SocketAddr, Option<String>)> {
        anyhow::ensure!(
            self.view_rate.is_finite() && self.view_rate > 0.0 && self.view_rate <= 240.0,
            "--view-rate must be in (0, 240] frames per second, got {}",
            self.view_rate
        );
        anyhow::ensure!(
            self.path_seconds.is_finite() && self.path_seconds >= 0.0 && self.path_seconds <= 600.0,
            "--path-seconds must be in [0, 600], got {}",
            self.path_seconds
        );
        listen_addr(&self.listen)
    }
}

#[cfg(feature = "view")]
pub fn run(args: ViewArgs) -> anyhow::Result<()> {
    use crate::services::launch;
    use crate::services::view::channels::Channels;
    use crate::services::view::{ViewOptions, ViewStage};

    let addr = args.flags.check()?;
    if let Some(d) = args.duration {
        anyhow::ensure!(
            d.is_finite() && d > 0.0,
            "--duration must be positive, got {d}"
        );
    }
    let picture = args.picture.resolve()?;
    let stop = crate::runtime::StopToken::on_signals()?;
    // Served first: a taken address fails now, and the app can connect while the pipeline
    // starts.
    let channels = Channels::serve(addr, &format!("shared-intent {}", args.prefix))?;
    eprintln!(
        "view: serving the Foxglove WebSocket protocol on ws://{} for pipeline {} ({} frames/s); \
         open it in Foxglove with Open connection → Foxglove WebSocket",
        channels.addr, args.prefix, args.flags.view_rate
    );
    if !wait_for_pipeline(&args.prefix, &stop)? {
        return Ok(());
    }
    let mut stage = ViewStage::new(
        ViewOptions {
            prefix: args.prefix.clone(),
            rate_hz: args.flags.view_rate,
            path_seconds: args.flags.path_seconds,
            command_timeout_ms: picture.command_timeout_ms,
            duration_s: args.duration,
            field: Some(picture.field),
            arm: picture.arm,
            obstacles: picture.obstacles,
        },
        channels,
    );
    launch::tool_on_iceoryx(&args.prefix, &mut stage, &stop)?;
    Ok(())
}

/// Waits until the pipeline's own readers are connected (two on hand_pose, one on intent,
/// one on command: what `publish` waits for before its first pose). The view subscribes
/// only then, so it never stands in for one of them in that count and lets the publisher
/// start before infer, blend or actuate listen. Returns `false` when stopped first.
#[cfg(feature = "view")]
fn wait_for_pipeline(prefix: &str, stop: &crate::runtime::StopToken) -> anyhow::Result<bool> {
    use anyhow::Context;
    use ipc_types::Topic;

    use crate::runtime::iceoryx::IceoryxTransport;
    use crate::runtime::Transport;

    let depth = crate::services::PipelineConfig::default().queue_depth;
    let mut t = IceoryxTransport::open(prefix, "view", depth)
        .with_context(|| format!("view: opening the iceoryx2 node of {prefix}"))?;
    let mut said = false;
    loop {
        let mut ready = true;
        for (topic, need) in [
            (Topic::HandPose, 2),
            (Topic::Intent, 1),
            (Topic::Command, 1),
        ] {
            ready &= t.readers(topic)?.is_some_and(|n| n >= need);
        }
        if ready {
            return Ok(true);
        }
        if stop.requested() {
            return Ok(false);
        }
        if !said {
            eprintln!("view: waiting for the pipeline {prefix} (its infer, blend and actuate)");
            said = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[cfg(not(feature = "view"))]
pub fn run(_args: ViewArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the Foxglove view: rebuild with `cargo build --release --features view`"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_a_non_loopback_address_warns() {
        let (a, w) = listen_addr("127.0.0.1:8765").unwrap();
        assert_eq!(a.port(), 8765);
        assert!(w.is_none());
        assert!(listen_addr("[::1]:0").unwrap().1.is_none());
        let (_, w) = listen_addr("0.0.0.0:8765").unwrap();
        assert!(w.unwrap().contains("NOT a loopback"));
        assert!(listen_addr("8765").is_err());
    }

    #[test]
    fn a_point_is_three_finite_numbers() {
        assert_eq!(parse_point("0.1, -2,3").unwrap(), Point([0.1, -2.0, 3.0]));
        assert!(parse_point("1,2").unwrap_err().contains("X,Y,Z"));
        assert!(parse_point("1,nan,2").unwrap_err().contains("\"nan\""));
        assert!(parse_point("1,x,2").is_err());
    }
}
