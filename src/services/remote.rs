//! Running the bridge (feature `zenoh`): one Zenoh session for the host, and the bridge's two
//! directions as two stages on two threads — iceoryx2 → Zenoh and Zenoh → iceoryx2 — each
//! on a [`Crossing`] of this host's iceoryx2 pipeline and the session.
//!
//! Two threads rather than one stage with both directions: each direction sleeps on its own
//! inputs' wake-up (an iceoryx2 listener, the Zenoh inbox), so an answer coming back never
//! waits for the next pose going out, nor the other way round.

use std::sync::Arc;

use anyhow::Context;
use ipc_types::Topic;

use super::bridge::BridgeStage;
use super::bridge_config::{BridgeConfig, ZenohMode};
use super::config::PipelineConfig;
use crate::runtime::crossing::Crossing;
use crate::runtime::iceoryx::IceoryxTransport;
use crate::runtime::report::ServiceReport;
use crate::runtime::scheduling::{chain_depth, settle};
use crate::runtime::{run, RunOptions, StopToken};
use crate::zenoh_edge::{zenoh, LinkFigures, ZenohLink, ZenohTransport};

/// The Zenoh session configuration of `b`: its mode and endpoints, multicast scouting off
/// (nothing is announced to, or discovered on, the local network: peers are named).
pub fn zenoh_config(b: &BridgeConfig) -> anyhow::Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let mode = match b.mode {
        ZenohMode::Peer => "\"peer\"",
        ZenohMode::Client => "\"client\"",
    };
    let set = |c: &mut zenoh::Config, key: &str, value: &str| {
        c.insert_json5(key, value)
            .map_err(|e| anyhow::anyhow!("Zenoh config {key} = {value}: {e}"))
    };
    set(&mut c, "mode", mode)?;
    set(&mut c, "listen/endpoints", &json(&b.listen_endpoints()))?;
    set(&mut c, "connect/endpoints", &json(&b.connect_endpoints()))?;
    // Zenoh's defaults for the rest: a peer keeps retrying its connect endpoints in the
    // background (the other host may start later or come back), a client fails at once.
    set(&mut c, "scouting/multicast/enabled", "false")?;
    // Poses and answers go at InteractiveHigh with congestion control Drop. Zenoh's default
    // queue for that priority holds 2 batches, and each express message closes its own, so
    // a send thread that a busy host delays for a couple of message intervals drops
    // messages the other side would still have judged fresh (found with a Python operator
    // on a loaded host: 2-3 % of the answers lost, every pose executed). 16 batches (Zenoh's
    // most) ride out such a delay; freshness is still judged on arrival, so a message that
    // waited too long is refused there, and a stalled link still drops once they are full.
    set(
        &mut c,
        "transport/link/tx/queue/size/interactive_high",
        "16",
    )?;
    if let Some(t) = &b.tls {
        let file = |field: &str, p: &std::path::Path| -> anyhow::Result<String> {
            anyhow::ensure!(
                p.is_file(),
                "bridge.tls.{field}: {} is not a readable file",
                p.display()
            );
            Ok(serde_json::to_string(&p.display().to_string())?)
        };
        let (ca, cert, key) = (
            file("ca", &t.ca)?,
            file("cert", &t.cert)?,
            file("key", &t.key)?,
        );
        set(&mut c, "transport/link/tls/root_ca_certificate", &ca)?;
        set(&mut c, "transport/link/tls/listen_certificate", &cert)?;
        set(&mut c, "transport/link/tls/listen_private_key", &key)?;
        set(&mut c, "transport/link/tls/connect_certificate", &cert)?;
        set(&mut c, "transport/link/tls/connect_private_key", &key)?;
        set(&mut c, "transport/link/tls/enable_mtls", "true")?;
        let verify = if t.verify_name { "true" } else { "false" };
        set(&mut c, "transport/link/tls/verify_name_on_connect", verify)?;
    }
    if let Some(names) = &b.operators {
        set(
            &mut c,
            "access_control",
            &access_control(b, names)?.to_string(),
        )?;
    }
    Ok(c)
}

/// Zenoh's access control for `operators` (certificate common names): everything is denied
/// but, for them, publishing the topics this side receives, getting the topics it sends, and
/// the subscriber declarations that route those. A peer with a certificate of another name
/// (or none) gets nothing through, in either direction.
fn access_control(b: &BridgeConfig, names: &[String]) -> anyhow::Result<serde_json::Value> {
    let keys = |topics: Vec<Topic>| -> Vec<String> {
        topics
            .into_iter()
            .map(|t| format!("{}/{}", b.key_prefix, t.suffix()))
            .collect()
    };
    let receive = keys(b.receive_topics().map_err(anyhow::Error::msg)?);
    let send = keys(b.send_topics().map_err(anyhow::Error::msg)?);
    let all: Vec<String> = receive.iter().chain(&send).cloned().collect();
    Ok(serde_json::json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": [
            {"id": "operator_publishes", "messages": ["put"], "flows": ["ingress"],
             "permission": "allow", "key_exprs": receive},
            {"id": "operator_reads", "messages": ["put"], "flows": ["egress"],
             "permission": "allow", "key_exprs": send},
            {"id": "routing", "messages": ["declare_subscriber"], "flows": ["ingress", "egress"],
             "permission": "allow", "key_exprs": all},
        ],
        "subjects": [{"id": "operators", "cert_common_names": names}],
        "policies": [{"rules": ["operator_publishes", "operator_reads", "routing"],
                      "subjects": ["operators"]}],
    }))
}

/// What the bridge did, per direction, and the link's figures.
pub struct BridgeReport {
    pub outgoing: ServiceReport,
    pub incoming: ServiceReport,
    pub link: LinkFigures,
}

/// What one direction's thread returns: its report, and the link figures (incoming only).
type DirectionResult = anyhow::Result<(ServiceReport, Option<LinkFigures>)>;

/// One direction: `topics` from this host's iceoryx2 to the session (`outgoing`), or from
/// the session to iceoryx2.
fn direction(
    cfg: &PipelineConfig,
    link: Arc<ZenohLink>,
    topics: Vec<Topic>,
    outgoing: bool,
    stop: &StopToken,
) -> DirectionResult {
    let role = if outgoing { "bridge_out" } else { "bridge_in" };
    let timeout_ns = cfg.actuate.command_timeout_ms * 1_000_000;
    let max_excess_ns = cfg
        .bridge
        .max_link_delay_ms
        .map_or(timeout_ns, |ms| ms * 1_000_000);
    // The runner sleeps on the first topic (see `BridgeStage::new`).
    let depth = chain_depth(topics.first().copied());
    let scheduling = settle(cfg.wait, cfg.realtime_priority, role, depth);
    let opts = RunOptions::settled(&scheduling, cfg.period_ns());
    let iox = IceoryxTransport::open(&cfg.prefix, role, cfg.queue_depth)
        .with_context(|| format!("{role}: opening the iceoryx2 ports of {}", cfg.prefix))?;
    let zt = ZenohTransport::new(link, role, max_excess_ns, cfg.queue_depth);
    if outgoing {
        let mut stage = BridgeStage::new(role, topics)?;
        if cfg.bridge.goals_every_ms > 0 {
            stage = stage.reannouncing_goals(cfg.bridge.goals_every_ms * 1_000_000);
        }
        let mut t = Crossing::new(iox, zt);
        let report = run(&mut t, &mut stage, &opts, stop)?;
        Ok((report, None))
    } else {
        let mut stage = BridgeStage::new(role, topics)?.watching_silence(timeout_ns);
        let mut t = Crossing::new(zt, iox);
        let report = run(&mut t, &mut stage, &opts, stop)?;
        Ok((report, Some(t.from.figures())))
    }
}

/// Runs both directions of the bridge of `cfg.bridge` until `stop` (or a failure of either,
/// which stops the other).
pub fn run_bridge(cfg: &PipelineConfig, stop: &StopToken) -> anyhow::Result<BridgeReport> {
    let b = &cfg.bridge;
    let send = b.send_topics().map_err(anyhow::Error::msg)?;
    let receive = b.receive_topics().map_err(anyhow::Error::msg)?;
    let link = ZenohLink::open(zenoh_config(b)?, &b.key_prefix).with_context(|| {
        format!(
            "{} side: opening the Zenoh session (listen {:?}, connect {:?})",
            b.side.name(),
            b.listen_endpoints(),
            b.connect_endpoints()
        )
    })?;
    if let Some(names) = &b.operators {
        link.log_refused_peers(names)
            .context("watching for peers the operator rule refuses")?;
    }
    eprintln!(
        "bridge ({} side, Zenoh id {}): sending {:?}, receiving {:?}; listen {:?}, connect {:?}",
        b.side.name(),
        link.id(),
        send.iter().map(|t| t.suffix()).collect::<Vec<_>>(),
        receive.iter().map(|t| t.suffix()).collect::<Vec<_>>(),
        b.listen_endpoints(),
        b.connect_endpoints()
    );
    let spawn = |topics: Vec<Topic>, outgoing: bool| {
        let cfg = cfg.clone();
        let link = link.clone();
        let stop = stop.clone();
        std::thread::Builder::new()
            .name(if outgoing { "bridge_out" } else { "bridge_in" }.into())
            .spawn(move || {
                let r = direction(&cfg, link, topics, outgoing, &stop);
                if r.is_err() {
                    stop.request();
                }
                r
            })
            .context("cannot start a bridge thread")
    };
    let out = spawn(send, true)?;
    let inc = spawn(receive, false)?;
    let join =
        |h: std::thread::JoinHandle<anyhow::Result<(ServiceReport, Option<LinkFigures>)>>| {
            h.join()
                .map_err(|_| anyhow::anyhow!("a bridge thread panicked"))?
        };
    let out = join(out);
    let inc = join(inc);
    let _ = link.close();
    let (outgoing, _) = out.context("the outgoing direction (iceoryx2 → Zenoh)")?;
    let (incoming, figures) = inc.context("the incoming direction (Zenoh → iceoryx2)")?;
    Ok(BridgeReport {
        outgoing,
        incoming,
        link: figures.unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::services::bridge_config::{Side, TlsConfig};

    #[test]
    fn zenoh_takes_the_bridge_settings_tls_and_access_control_included() {
        zenoh_config(&BridgeConfig::default()).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let file = |n: &str| {
            let p = dir.path().join(n);
            std::fs::write(&p, "placeholder, read only when a link opens").unwrap();
            p
        };
        let b = BridgeConfig {
            side: Side::Robot,
            listen: Some(vec!["tls/127.0.0.1:7447".into()]),
            tls: Some(TlsConfig {
                ca: file("ca.pem"),
                cert: file("robot.pem"),
                key: file("robot.key"),
                verify_name: true,
            }),
            operators: Some(vec!["operator".into()]),
            ..BridgeConfig::default()
        };
        b.validate().unwrap();
        zenoh_config(&b).unwrap();
        let acl = access_control(&b, &["operator".into()]).unwrap();
        assert_eq!(
            acl["rules"][0]["key_exprs"],
            serde_json::json!(["shared_intent/hand_pose", "shared_intent/goals"])
        );
        // A missing file is named.
        let missing = BridgeConfig {
            tls: Some(TlsConfig {
                ca: dir.path().join("nope.pem"),
                ..b.tls.clone().unwrap()
            }),
            ..b.clone()
        };
        let e = zenoh_config(&missing).unwrap_err().to_string();
        assert!(e.contains("bridge.tls.ca") && e.contains("nope.pem"), "{e}");
    }
}
