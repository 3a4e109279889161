//! Zenoh in the format of ROS 2's own Zenoh middleware (rmw_zenoh): data keys with RIHS01
//! hashes, the 33-byte attachment, liveliness tokens for the node and its entities.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use tokio::sync::mpsc;
use xxhash_rust::xxh3::xxh3_128;
use zenoh::Wait;
use zenoh::bytes::ZBytes;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};

use super::{
    NodeIdentity, QosKind, Transport, TransportError, TransportKind, WindInput, already_advertised,
};
use crate::msg::{RosMessage, WindField};

/// Environment variable naming a Zenoh config file, as rmw_zenoh reads it.
pub const SESSION_CONFIG_URI_ENV: &str = "ZENOH_SESSION_CONFIG_URI";
/// Environment variable with `key=json5;key=json5` overrides, as rmw_zenoh reads it.
pub const CONFIG_OVERRIDE_ENV: &str = "ZENOH_CONFIG_OVERRIDE";

/// Node ids of a shared session are this far apart; a node's entities take the ids after its
/// own.
pub const NODE_ID_STRIDE: u64 = 1000;

/// The port where rmw_zenoh nodes look for their router (`rmw_zenohd`, `zenohd`).
pub const ROUTER_PORT: u16 = 7447;

/// How the Zenoh session is set up.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ZenohOptions {
    /// TCP port to listen on, on 127.0.0.1 only, and nothing else (`0` = any free port);
    /// `None` (the default) meets peers the way rmw_zenoh does (see [`Rendezvous`]). Ignored
    /// when a config file is used.
    pub listen_port: Option<u16>,
    /// A router (`zenohd`, `rmw_zenohd`) to connect to, e.g. `tcp/192.0.2.7:7447`
    /// (default: none).
    pub router: Option<String>,
    /// A Zenoh JSON5 config file for anything else (TLS, access control); replaces the
    /// built-in session config (default: none; then `ZENOH_SESSION_CONFIG_URI` if set).
    pub config_file: Option<PathBuf>,
    /// The value of `ZENOH_SESSION_CONFIG_URI` (see [`Self::with_env`]).
    pub session_config_uri: Option<String>,
    /// The value of `ZENOH_CONFIG_OVERRIDE`, applied last (see [`Self::with_env`]).
    pub config_override: Option<String>,
}

/// Where the built-in session (no explicit port, no config file) meets its peers.
///
/// rmw_zenoh nodes are peers that connect to `tcp/localhost:7447`, where a router is expected.
/// The twin does the same when something answers there (a router, or another twin that got
/// there first) and listens itself on a free loopback port, so that peers it learns of by
/// gossip can reach it directly. When nothing answers, the twin holds the rendezvous itself:
/// it listens on 127.0.0.1:7447 so that subscribers configured like rmw_zenoh find it alone,
/// and a second twin joins it. Either way it never binds a port something else holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rendezvous {
    /// Nothing answered on port 7447: listen there (127.0.0.1), connect nowhere.
    Host,
    /// This endpoint answered on port 7447: connect to it, listen on a free 127.0.0.1 port.
    Join(String),
    /// The caller named where to listen or connect: the built-in config adds nothing.
    Explicit,
}

impl std::fmt::Display for Rendezvous {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Host => write!(
                f,
                ", listening on tcp/127.0.0.1:{ROUTER_PORT} (no router there)"
            ),
            Self::Join(endpoint) => write!(f, ", connected to {endpoint}"),
            Self::Explicit => Ok(()),
        }
    }
}

impl Rendezvous {
    /// Looks for a listener on port 7447 of the loopback interfaces (200 ms at most each).
    pub fn probe() -> Self {
        let candidates = [
            (std::net::IpAddr::from([127, 0, 0, 1]), "tcp/127.0.0.1"),
            (
                std::net::IpAddr::from(std::net::Ipv6Addr::LOCALHOST),
                "tcp/[::1]",
            ),
        ];
        for (ip, prefix) in candidates {
            let address = std::net::SocketAddr::new(ip, ROUTER_PORT);
            if std::net::TcpStream::connect_timeout(&address, Duration::from_millis(200)).is_ok() {
                return Self::Join(format!("{prefix}:{ROUTER_PORT}"));
            }
        }
        Self::Host
    }
}

impl ZenohOptions {
    /// Takes `ZENOH_SESSION_CONFIG_URI` and `ZENOH_CONFIG_OVERRIDE` from the environment.
    pub fn with_env(mut self) -> Self {
        self.session_config_uri = std::env::var(SESSION_CONFIG_URI_ENV)
            .ok()
            .filter(|v| !v.is_empty());
        self.config_override = std::env::var(CONFIG_OVERRIDE_ENV)
            .ok()
            .filter(|v| !v.is_empty());
        self
    }

    /// Whether the built-in config would look for a router on port 7447: no config file, no
    /// explicit port, no router, and no `connect/endpoints` or `listen/endpoints` override.
    pub fn wants_rendezvous(&self) -> bool {
        let overridden = self.config_override.as_deref().is_some_and(|o| {
            o.split(';').any(|item| {
                let key = item.split_once('=').map_or(item, |(k, _)| k).trim();
                key.starts_with("connect") || key.starts_with("listen")
            })
        });
        self.config_file.is_none()
            && self.session_config_uri.is_none()
            && self.listen_port.is_none()
            && self.router.is_none()
            && !overridden
    }

    /// The session config, with the rendezvous probed when [`Self::wants_rendezvous`].
    pub fn config(&self) -> Result<zenoh::Config, TransportError> {
        let rendezvous = if self.wants_rendezvous() {
            Rendezvous::probe()
        } else {
            Rendezvous::Explicit
        };
        self.config_with(&rendezvous)
    }

    /// The session config: a file (explicit, else `ZENOH_SESSION_CONFIG_URI`) or the built-in
    /// peer config (multicast scouting off, endpoints on loopback as `rendezvous` says), then
    /// the router endpoint, then `ZENOH_CONFIG_OVERRIDE`.
    pub fn config_with(&self, rendezvous: &Rendezvous) -> Result<zenoh::Config, TransportError> {
        let fail = |context: String, e: zenoh::Error| TransportError::Zenoh {
            context,
            reason: e.to_string(),
        };
        let file = self.config_file.clone().or_else(|| {
            self.session_config_uri
                .as_ref()
                .map(|u| PathBuf::from(u.strip_prefix("file://").unwrap_or(u)))
        });
        let mut config = match &file {
            Some(path) => zenoh::Config::from_file(path)
                .map_err(|e| fail(format!("config file {}", path.display()), e))?,
            None => {
                let mut c = zenoh::Config::default();
                let (listen, connect) = match (self.listen_port, rendezvous) {
                    (Some(port), _) => (format!("[\"tcp/127.0.0.1:{port}\"]"), "[]".to_owned()),
                    (None, Rendezvous::Host) => (
                        format!("[\"tcp/127.0.0.1:{ROUTER_PORT}\"]"),
                        "[]".to_owned(),
                    ),
                    (None, Rendezvous::Join(endpoint)) => (
                        "[\"tcp/127.0.0.1:0\"]".to_owned(),
                        format!("[\"{endpoint}\"]"),
                    ),
                    (None, Rendezvous::Explicit) => {
                        ("[\"tcp/127.0.0.1:0\"]".to_owned(), "[]".to_owned())
                    }
                };
                for (key, value) in [
                    ("mode", "\"peer\"".to_owned()),
                    ("listen/endpoints", listen),
                    ("connect/endpoints", connect),
                    ("scouting/multicast/enabled", "false".to_owned()),
                ] {
                    c.insert_json5(key, &value)
                        .map_err(|e| fail(format!("built-in setting {key}={value}"), e))?;
                }
                c
            }
        };
        if let Some(router) = &self.router {
            let value = serde_json::to_string(&[router]).unwrap_or_default();
            config
                .insert_json5("connect/endpoints", &value)
                .map_err(|e| fail(format!("router endpoint `{router}`"), e))?;
        }
        if let Some(overrides) = &self.config_override {
            for item in overrides
                .split(';')
                .map(str::trim)
                .filter(|s| !s.is_empty())
            {
                let (key, value) =
                    item.split_once('=')
                        .ok_or_else(|| TransportError::Environment {
                            variable: CONFIG_OVERRIDE_ENV,
                            value: item.to_owned(),
                            reason: "expected `key=value` (value in JSON5)".into(),
                        })?;
                config.insert_json5(key.trim(), value.trim()).map_err(|e| {
                    TransportError::Environment {
                        variable: CONFIG_OVERRIDE_ENV,
                        value: item.to_owned(),
                        reason: e.to_string(),
                    }
                })?;
            }
        }
        Ok(config)
    }
}

/// `/` becomes `%`, and an empty name a lone `%`, as in rmw_zenoh's liveliness keys.
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_owned()
    } else {
        name.replace('/', "%")
    }
}

/// The data key `<domain>/<topic without leading slash>/<dds type>/<RIHS01 hash>`.
pub fn data_key(domain_id: u16, topic: &str, dds_type: &str, type_hash: &str) -> String {
    format!(
        "{domain_id}/{}/{dds_type}/{type_hash}",
        topic.trim_matches('/')
    )
}

/// GID of an entity: XXH3-128 of its liveliness key, low 64 bits then high 64 bits, LE.
pub fn gid(liveliness_key: &str) -> [u8; 16] {
    xxh3_128(liveliness_key.as_bytes()).to_le_bytes()
}

/// The 33-byte attachment: `i64 sequence | i64 source timestamp ns | 0x10 | 16-byte GID`.
pub fn attachment(sequence: i64, source_timestamp_ns: i64, gid: [u8; 16]) -> ZBytes {
    zenoh_ext::z_serialize(&(sequence, source_timestamp_ns, gid))
}

/// Decodes an attachment made by [`attachment`] (or by rmw_zenoh).
pub fn parse_attachment(bytes: &ZBytes) -> Option<(i64, i64, [u8; 16])> {
    zenoh_ext::z_deserialize(bytes).ok()
}

struct TopicWriter {
    type_name: &'static str,
    publisher: Publisher<'static>,
    _token: LivelinessToken,
    gid: [u8; 16],
    sequence: i64,
}

/// A Zenoh session speaking rmw_zenoh's format for one node.
pub struct ZenohTransport {
    session: zenoh::Session,
    identity: NodeIdentity,
    zid: String,
    next_entity_id: u64,
    node_id: u64,
    _node_token: LivelinessToken,
    node_key: String,
    rendezvous: Rendezvous,
    owns_session: bool,
    writers: HashMap<String, TopicWriter>,
    readers: Vec<(Subscriber<()>, LivelinessToken)>,
    dropped: Arc<AtomicU64>,
}

impl ZenohTransport {
    /// Opens the session and declares the node's liveliness token.
    pub async fn open(
        identity: NodeIdentity,
        options: &ZenohOptions,
    ) -> Result<Self, TransportError> {
        let (session, rendezvous) = open_session(options).await?;
        let mut node = Self::on_session(session, rendezvous, identity, 0)?;
        node.owns_session = true;
        Ok(node)
    }

    /// Declares node number `index` of a session shared by several nodes (a fleet); closing
    /// it undeclares only its own entities. Node and entity ids stay unique in the session.
    pub fn on_session(
        session: zenoh::Session,
        rendezvous: Rendezvous,
        identity: NodeIdentity,
        index: u64,
    ) -> Result<Self, TransportError> {
        let zid = session.zid().to_string();
        let node_id = index * NODE_ID_STRIDE;
        let node_key = format!(
            "@ros2_lv/{}/{zid}/{node_id}/{node_id}/NN/%/{}/{}",
            identity.domain_id,
            mangle(&identity.namespace),
            mangle(&identity.name),
        );
        let node_token = declare_token(&session, &node_key)?;
        Ok(Self {
            session,
            identity,
            zid,
            next_entity_id: node_id + 1,
            node_id,
            _node_token: node_token,
            node_key,
            rendezvous,
            owns_session: false,
            writers: HashMap::new(),
            readers: Vec::new(),
            dropped: Arc::new(AtomicU64::new(0)),
        })
    }

    /// The session's Zenoh id, as it appears in the liveliness keys.
    pub fn zid(&self) -> &str {
        &self.zid
    }

    /// How the session met its peers.
    pub fn rendezvous(&self) -> &Rendezvous {
        &self.rendezvous
    }

    /// The node's liveliness key.
    pub fn node_liveliness_key(&self) -> &str {
        &self.node_key
    }

    fn entity_key(
        &mut self,
        kind: &str,
        topic: &str,
        dds_type: &str,
        hash: &str,
        qos: QosKind,
    ) -> String {
        let id = self.next_entity_id;
        self.next_entity_id += 1;
        format!(
            "@ros2_lv/{}/{}/{}/{id}/{kind}/%/{}/{}/{}/{dds_type}/{hash}/{}",
            self.identity.domain_id,
            self.zid,
            self.node_id,
            mangle(&self.identity.namespace),
            mangle(&self.identity.name),
            mangle(topic),
            qos.rmw_zenoh_string()
        )
    }

    /// Undeclares everything and closes the session if this node opened it.
    pub async fn close(self) -> Result<(), TransportError> {
        drop(self.writers);
        drop(self.readers);
        drop(self._node_token);
        if !self.owns_session {
            return Ok(());
        }
        self.session
            .close()
            .await
            .map_err(|e| TransportError::Zenoh {
                context: "closing the session".into(),
                reason: e.to_string(),
            })
    }
}

/// Opens a session as `options` say. When the built-in config chose to hold port 7447 and
/// another process took it in the meantime (two twins started together), the session joins
/// that process instead: one retry, never a collision.
pub async fn open_session(
    options: &ZenohOptions,
) -> Result<(zenoh::Session, Rendezvous), TransportError> {
    let fail = |e: zenoh::Error| TransportError::Zenoh {
        context: "opening the session".into(),
        reason: e.to_string(),
    };
    if !options.wants_rendezvous() {
        let session = zenoh::open(options.config_with(&Rendezvous::Explicit)?)
            .await
            .map_err(fail)?;
        return Ok((session, Rendezvous::Explicit));
    }
    let mut rendezvous = Rendezvous::probe();
    for attempt in 0..3 {
        match zenoh::open(options.config_with(&rendezvous)?).await {
            Ok(session) => return Ok((session, rendezvous)),
            Err(e) if rendezvous == Rendezvous::Host && attempt < 2 => {
                tracing::debug!("zenoh: port {ROUTER_PORT} was taken meanwhile ({e}); joining");
                tokio::time::sleep(Duration::from_millis(100)).await;
                rendezvous = Rendezvous::probe();
            }
            Err(e) => return Err(fail(e)),
        }
    }
    unreachable!("the last attempt returns")
}

fn declare_token(session: &zenoh::Session, key: &str) -> Result<LivelinessToken, TransportError> {
    session
        .liveliness()
        .declare_token(key.to_owned())
        .wait()
        .map_err(|e| TransportError::Zenoh {
            context: format!("liveliness token {key}"),
            reason: e.to_string(),
        })
}

fn now_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

impl Transport for ZenohTransport {
    fn kind(&self) -> TransportKind {
        TransportKind::Zenoh
    }

    fn advertise<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosKind,
    ) -> Result<(), TransportError> {
        let topic = self.identity.resolve_topic(topic)?;
        if already_advertised(
            &topic,
            self.writers.get(&topic).map(|w| w.type_name),
            M::TYPE_NAME,
        )? {
            return Ok(());
        }
        let (dds_type, hash) = (M::dds_type_name(), M::type_hash());
        let key = data_key(self.identity.domain_id, &topic, &dds_type, &hash);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .wait()
            .map_err(|e| TransportError::Zenoh {
                context: format!("publisher on {key}"),
                reason: e.to_string(),
            })?;
        let token_key = self.entity_key("MP", &topic, &dds_type, &hash, qos);
        let token = declare_token(&self.session, &token_key)?;
        self.writers.insert(
            topic,
            TopicWriter {
                type_name: M::TYPE_NAME,
                publisher,
                _token: token,
                gid: gid(&token_key),
                sequence: 0,
            },
        );
        Ok(())
    }

    fn publish<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosKind,
        message: &M,
    ) -> Result<(), TransportError> {
        self.advertise::<M>(topic, qos)?;
        let resolved = self.identity.resolve_topic(topic)?;
        let writer = self.writers.get_mut(&resolved).expect("advertised above");
        writer.sequence += 1;
        writer
            .publisher
            .put(message.to_cdr())
            .attachment(attachment(writer.sequence, now_ns(), writer.gid))
            .wait()
            .map_err(|e| TransportError::Zenoh {
                context: format!("put on {resolved}"),
                reason: e.to_string(),
            })
    }

    fn subscribe_wind(
        &mut self,
        topic: &str,
        sink: mpsc::Sender<WindInput>,
    ) -> Result<(), TransportError> {
        let topic = self.identity.resolve_topic(topic)?;
        let (dds_type, hash) = (WindField::dds_type_name(), WindField::type_hash());
        let key = data_key(self.identity.domain_id, &topic, &dds_type, &hash);
        let dropped = self.dropped.clone();
        let cb_topic = topic.clone();
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let input = WindInput::new(
                    TransportKind::Zenoh,
                    &cb_topic,
                    sample.payload().to_bytes().into_owned(),
                );
                if sink.try_send(input).is_err() {
                    dropped.fetch_add(1, Ordering::Relaxed);
                }
            })
            .wait()
            .map_err(|e| TransportError::Zenoh {
                context: format!("subscriber on {key}"),
                reason: e.to_string(),
            })?;
        let token_key = self.entity_key("MS", &topic, &dds_type, &hash, QosKind::Reliable);
        let token = declare_token(&self.session, &token_key)?;
        self.readers.push((subscriber, token));
        Ok(())
    }

    fn dropped_wind_inputs(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attachment_layout() {
        let bytes = attachment(7, 0x0102_0304_0506_0708, [0xab; 16])
            .to_bytes()
            .into_owned();
        let mut expected = 7i64.to_le_bytes().to_vec();
        expected.extend(0x0102_0304_0506_0708i64.to_le_bytes());
        expected.push(0x10);
        expected.extend([0xab; 16]);
        assert_eq!(bytes, expected);
        assert_eq!(
            parse_attachment(&ZBytes::from(bytes)),
            Some((7, 0x0102_0304_0506_0708, [0xab; 16]))
        );
    }

    #[test]
    fn gid_is_xxh3_128_low_then_high() {
        let key = "@ros2_lv/0/abc/0/0/NN/%/%/n";
        let h = xxh3_128(key.as_bytes());
        let g = gid(key);
        assert_eq!(g[..8], (h as u64).to_le_bytes());
        assert_eq!(g[8..], ((h >> 64) as u64).to_le_bytes());
    }

    #[test]
    fn keys_and_overrides() {
        assert_eq!(
            data_key(
                0,
                "/radiosonde/fix",
                "sensor_msgs::msg::dds_::NavSatFix_",
                "RIHS01_x"
            ),
            "0/radiosonde/fix/sensor_msgs::msg::dds_::NavSatFix_/RIHS01_x"
        );
        assert_eq!(mangle("/radiosonde/fix"), "%radiosonde%fix");
        let options = ZenohOptions {
            config_override: Some(
                "connect/endpoints=[\"tcp/127.0.0.1:7999\"];mode=\"client\"".into(),
            ),
            ..Default::default()
        };
        let config = options.config().unwrap();
        let text = format!("{config}");
        assert!(text.contains("tcp/127.0.0.1:7999"), "{text}");
        let bad = ZenohOptions {
            config_override: Some("mode".into()),
            ..Default::default()
        };
        let e = bad.config().unwrap_err().to_string();
        assert!(e.contains("ZENOH_CONFIG_OVERRIDE=mode"), "{e}");
        let bad = ZenohOptions {
            config_override: Some("no/such/key=1".into()),
            ..Default::default()
        };
        assert!(bad.config().is_err());
    }
}
