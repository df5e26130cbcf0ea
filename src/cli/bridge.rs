//! `shared-intent bridge`: this host's end of the two-host link over Zenoh (feature `zenoh`;
//! without it the subcommand says so, as `ros2` and `view` do).

use super::pipeline_args::PipelineArgs;
use crate::services::bridge_config::{Side, ZenohMode};

/// Arguments of `shared-intent bridge`.
#[derive(Debug, clap::Args)]
pub struct BridgeArgs {
    #[command(flatten)]
    pub pipeline: PipelineArgs,
    /// Which end this host is [default: robot].
    #[arg(long, value_enum)]
    pub side: Option<Side>,
    /// Zenoh session mode [default: peer].
    #[arg(long, value_enum)]
    pub mode: Option<ZenohMode>,
    /// Listen on this endpoint (tcp/HOST:PORT); repeatable [default: the robot side listens
    /// on tcp/127.0.0.1:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Connect to this endpoint (tcp/HOST:PORT); repeatable [default: the operator side
    /// connects to tcp/127.0.0.1:7447].
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// First part of every Zenoh key, KEY_PREFIX/<topic> [default: shared_intent].
    #[arg(long)]
    pub key_prefix: Option<String>,
    /// Write both directions' reports and the link figures (JSON) here when it stops.
    #[arg(long, value_name = "FILE")]
    pub report: Option<std::path::PathBuf>,
    /// Do not print the reports on exit.
    #[arg(long)]
    pub quiet: bool,
}

#[cfg(feature = "zenoh")]
pub fn run(args: BridgeArgs) -> anyhow::Result<()> {
    let stop = crate::runtime::StopToken::on_signals()?;
    // Zenoh's own warnings on stderr (RUST_LOG overrides), and a line for each refused TLS
    // handshake, which only Zenoh's log reports; the peers the operator rule refuses are
    // logged by the bridge itself (`run_bridge`).
    crate::zenoh_edge::init_bridge_log();
    let mut cfg = args.pipeline.load()?;
    let b = &mut cfg.bridge;
    if let Some(s) = args.side {
        b.side = s;
    }
    if let Some(m) = args.mode {
        b.mode = m;
    }
    if !args.listen.is_empty() {
        b.listen = Some(args.listen.clone());
    }
    if !args.connect.is_empty() {
        b.connect = Some(args.connect.clone());
    }
    if let Some(k) = &args.key_prefix {
        b.key_prefix = k.clone();
    }
    cfg.validate()?;
    let r = crate::services::remote::run_bridge(&cfg, &stop)?;
    eprintln!("bridge: link: {}", crate::zenoh_edge::describe(&r.link));
    if let Some(p) = &args.report {
        let json = serde_json::json!({
            "outgoing": r.outgoing,
            "incoming": r.incoming,
            "link": r.link,
        });
        std::fs::write(p, serde_json::to_string_pretty(&json)?)
            .map_err(|e| anyhow::anyhow!("cannot write the report {}: {e}", p.display()))?;
    }
    if !args.quiet {
        eprint!("{}{}", r.outgoing.table(), r.incoming.table());
    }
    Ok(())
}

/// The same policy as every bridge: the subcommand exists in every build and says which
/// feature it needs.
#[cfg(not(feature = "zenoh"))]
pub fn run(_args: BridgeArgs) -> anyhow::Result<()> {
    anyhow::bail!(
        "this shared-intent was built without the two-host bridge: rebuild with `cargo build --release --features zenoh`"
    )
}
