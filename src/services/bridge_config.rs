//! The `[bridge]` section of the pipeline config: how this host's bridge reaches the other
//! host over Zenoh and what it forwards. Parsed whether or not the binary has the `zenoh`
//! feature, so a config file means the same to every build.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use ipc_types::Topic;

/// Which end of the link this host is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// The operator station: hand poses and goals go out, commands and intents come in.
    Operator,
    /// The robot PC: hand poses and goals come in, commands and intents go out.
    Robot,
}

impl Side {
    /// The topics this side sends to the other host, by default.
    pub fn default_out(self) -> Vec<Topic> {
        match self {
            Side::Operator => vec![Topic::HandPose, Topic::Goals],
            Side::Robot => vec![Topic::Command, Topic::Intent],
        }
    }

    /// The topics this side takes from the other host, by default.
    pub fn default_in(self) -> Vec<Topic> {
        match self {
            Side::Operator => vec![Topic::Command, Topic::Intent],
            Side::Robot => vec![Topic::HandPose, Topic::Goals],
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Side::Operator => "operator",
            Side::Robot => "robot",
        }
    }
}

/// Zenoh's session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ZenohMode {
    /// Talks to other peers directly (listens and/or connects).
    Peer,
    /// Connects to a peer or router; never listens.
    Client,
}

/// The endpoint both sides use when none is configured: loopback only.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// TLS with mutual authentication: both hosts present a certificate signed by `ca`, and a
/// peer whose certificate `ca` did not sign is refused during the handshake.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsConfig {
    /// The certificate authority (PEM) that signed both hosts' certificates.
    pub ca: PathBuf,
    /// This host's certificate (PEM).
    pub cert: PathBuf,
    /// This host's private key (PEM).
    pub key: PathBuf,
    /// When connecting, check that the listening host's certificate names the address
    /// connected to (its subject alternative names), so a stolen certificate of another host
    /// signed by the same authority cannot impersonate it.
    #[serde(default = "yes")]
    pub verify_name: bool,
}

fn yes() -> bool {
    true
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BridgeConfig {
    pub side: Side,
    pub mode: ZenohMode,
    /// Endpoints to listen on (`tcp/HOST:PORT`). Default: the robot side listens on
    /// [`DEFAULT_ENDPOINT`] (loopback); a real link names its interface explicitly.
    pub listen: Option<Vec<String>>,
    /// Endpoints to connect to. Default: the operator side connects to [`DEFAULT_ENDPOINT`].
    pub connect: Option<Vec<String>>,
    /// First part of every Zenoh key: `KEY_PREFIX/<topic>`.
    pub key_prefix: String,
    /// Topics sent to the other host (default by `side`).
    pub send: Option<Vec<String>>,
    /// Topics taken from the other host (default by `side`).
    pub receive: Option<Vec<String>>,
    /// A message arriving this much later than the link's best recent delay is refused as
    /// stale, ms. Default: the robot side's command timeout, so nothing older reaches the arm.
    pub max_link_delay_ms: Option<u64>,
    /// What the link may add to the robot side's latencies measured since a pose's capture
    /// (`pose_to_infer`, `end_to_end`), µs at their budgets' percentile: those two include
    /// the hop from the operator's host, which is not the pipeline's to meet, so on the robot
    /// side their budgets are the pipeline's plus this. 5 ms: above what the bridge
    /// benchmark measures across the link on one machine, with room for a wired LAN; a
    /// slower link sets its own.
    pub link_budget_us: f64,
    /// How often the goal set is sent again toward the other host (Zenoh keeps no history for
    /// late joiners), ms.
    pub goals_every_ms: u64,
    /// TLS with mutual authentication (every endpoint then `tls/HOST:PORT`).
    pub tls: Option<TlsConfig>,
    /// Access control: only peers whose certificate has one of these common names may
    /// publish what this side receives (the robot side: `hand_pose`, `goals`) or read what
    /// it sends; anything from anyone else is dropped, and each peer so refused is logged
    /// once (see `zenoh_edge::refusals`). Needs `tls`.
    pub operators: Option<Vec<String>>,
}

impl Default for BridgeConfig {
    fn default() -> Self {
        Self {
            side: Side::Robot,
            mode: ZenohMode::Peer,
            listen: None,
            connect: None,
            key_prefix: ipc_types::DEFAULT_PREFIX.into(),
            send: None,
            receive: None,
            max_link_delay_ms: None,
            link_budget_us: 5000.0,
            goals_every_ms: 500,
            tls: None,
            operators: None,
        }
    }
}

/// A topic by its name below the prefix (`hand_pose`, `goals`, …).
pub fn parse_topic(name: &str) -> Result<Topic, String> {
    Topic::ALL
        .into_iter()
        .find(|t| t.suffix() == name)
        .ok_or_else(|| {
            let known: Vec<&str> = Topic::ALL.iter().map(|t| t.suffix()).collect();
            format!("unknown topic {name:?} (known: {})", known.join(", "))
        })
}

impl BridgeConfig {
    /// The effective listen endpoints.
    pub fn listen_endpoints(&self) -> Vec<String> {
        match (&self.listen, self.side, self.mode) {
            (Some(l), _, _) => l.clone(),
            (None, Side::Robot, ZenohMode::Peer) if self.connect.is_none() => {
                vec![DEFAULT_ENDPOINT.into()]
            }
            _ => Vec::new(),
        }
    }

    /// The effective connect endpoints.
    pub fn connect_endpoints(&self) -> Vec<String> {
        match (&self.connect, self.side) {
            (Some(c), _) => c.clone(),
            (None, Side::Operator) => vec![DEFAULT_ENDPOINT.into()],
            (None, Side::Robot) if self.mode == ZenohMode::Client => {
                vec![DEFAULT_ENDPOINT.into()]
            }
            _ => Vec::new(),
        }
    }

    fn topics(list: &Option<Vec<String>>, default: Vec<Topic>) -> Result<Vec<Topic>, String> {
        match list {
            None => Ok(default),
            Some(names) => names.iter().map(|n| parse_topic(n)).collect(),
        }
    }

    pub fn send_topics(&self) -> Result<Vec<Topic>, String> {
        Self::topics(&self.send, self.side.default_out())
    }

    pub fn receive_topics(&self) -> Result<Vec<Topic>, String> {
        Self::topics(&self.receive, self.side.default_in())
    }

    /// Refuses what cannot work; the error names the field (below `bridge.`).
    pub fn validate(&self) -> Result<(), (String, String)> {
        let field = |f: &str, r: String| Err((format!("bridge.{f}"), r));
        if let Err(e) = ipc_types::ServiceNames::new(&self.key_prefix) {
            return field("key_prefix", e.to_string());
        }
        let send = match self.send_topics() {
            Ok(t) => t,
            Err(e) => return field("send", e),
        };
        let receive = match self.receive_topics() {
            Ok(t) => t,
            Err(e) => return field("receive", e),
        };
        if let Some(t) = send.iter().find(|t| receive.contains(t)) {
            return field(
                "send",
                format!(
                    "{} is also received: it would loop between the hosts",
                    t.suffix()
                ),
            );
        }
        if self.mode == ZenohMode::Client && !self.listen_endpoints().is_empty() {
            return field(
                "listen",
                "a Zenoh client does not listen (use mode = \"peer\")".into(),
            );
        }
        for (name, list) in [
            ("listen", self.listen_endpoints()),
            ("connect", self.connect_endpoints()),
        ] {
            for e in &list {
                let ok = e.split_once('/').is_some_and(|(proto, addr)| {
                    matches!(proto, "tcp" | "tls") && addr.contains(':')
                });
                if !ok {
                    return field(name, format!("{e:?} is not tcp/HOST:PORT or tls/HOST:PORT"));
                }
            }
        }
        if self.listen_endpoints().is_empty() && self.connect_endpoints().is_empty() {
            return field(
                "connect",
                "neither listens nor connects: nothing could reach this host".into(),
            );
        }
        if self.tls.is_some() {
            let plain = self
                .listen_endpoints()
                .into_iter()
                .chain(self.connect_endpoints())
                .find(|e| !e.starts_with("tls/"));
            if let Some(e) = plain {
                return field("listen", format!("{e:?} is not a tls/ endpoint, but tls is configured: it would accept peers without a certificate"));
            }
        }
        match &self.operators {
            Some(_) if self.tls.is_none() => {
                return field(
                    "operators",
                    "needs tls: without certificates nobody can be told apart".into(),
                )
            }
            Some(o) if o.is_empty() || o.iter().any(|n| n.trim().is_empty()) => {
                return field(
                    "operators",
                    "must list at least one non-empty common name".into(),
                )
            }
            _ => {}
        }
        if self.max_link_delay_ms == Some(0) {
            return field("max_link_delay_ms", "must be positive".into());
        }
        if !(self.link_budget_us.is_finite() && self.link_budget_us >= 0.0) {
            return field(
                "link_budget_us",
                format!("must be a non-negative number, got {}", self.link_budget_us),
            );
        }
        if !(1..=60_000).contains(&self.goals_every_ms) {
            return field("goals_every_ms", "must be in 1..=60000".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_stay_on_loopback_and_mirror_each_other() {
        let robot = BridgeConfig::default();
        assert_eq!(robot.listen_endpoints(), [DEFAULT_ENDPOINT]);
        assert!(robot.connect_endpoints().is_empty());
        let op = BridgeConfig {
            side: Side::Operator,
            ..BridgeConfig::default()
        };
        assert!(op.listen_endpoints().is_empty());
        assert_eq!(op.connect_endpoints(), [DEFAULT_ENDPOINT]);
        assert_eq!(op.send_topics().unwrap(), robot.receive_topics().unwrap());
        assert_eq!(op.receive_topics().unwrap(), robot.send_topics().unwrap());
        robot.validate().unwrap();
        op.validate().unwrap();
    }

    #[test]
    fn bad_settings_are_refused_by_field() {
        let bad = |c: BridgeConfig| c.validate().unwrap_err().0;
        let d = BridgeConfig::default;
        assert_eq!(
            bad(BridgeConfig {
                send: Some(vec!["hand_pose".into()]),
                ..d()
            }),
            "bridge.send"
        );
        assert_eq!(
            bad(BridgeConfig {
                receive: Some(vec!["poses".into()]),
                ..d()
            }),
            "bridge.receive"
        );
        assert_eq!(
            bad(BridgeConfig {
                listen: Some(vec!["udp/1.2.3.4:5".into()]),
                ..d()
            }),
            "bridge.listen"
        );
        assert_eq!(
            bad(BridgeConfig {
                mode: ZenohMode::Client,
                listen: Some(vec!["tcp/127.0.0.1:1".into()]),
                ..d()
            }),
            "bridge.listen"
        );
        assert!(parse_topic("poses").unwrap_err().contains("hand_pose"));
    }
}
