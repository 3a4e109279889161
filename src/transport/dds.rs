//! ROS 2 over DDS with ros2-client: a participant built here (domain, localhost-only), ROS 2
//! QoS profiles, `/clock` as `rosgraph_msgs/msg/Clock` only (no ros2-client spinner), readers under
//! tokio.

use std::any::Any;
use std::collections::HashMap;
use std::convert::Infallible;
use std::net::Ipv4Addr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use futures::StreamExt;
use ros2_client::dds::rustdds::{self, DomainParticipantBuilder, RepresentationIdentifier, no_key};
use ros2_client::qos::{Durability, History, Liveliness, QosProfile, Reliability, WhenFull};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, Publisher, Subscription,
};
use tokio::sync::mpsc;
use tokio::task::JoinHandle;

use super::{
    NodeIdentity, QosKind, Transport, TransportError, TransportKind, WindInput, already_advertised,
};
use crate::msg::{RosMessage, WindField};

/// How far DDS discovery reaches.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Only 127.0.0.1: nothing leaves the machine (default).
    #[default]
    Localhost,
    /// Every interface, with multicast discovery, as a default ROS 2 install does.
    Subnet,
}

/// How the DDS participant is set up.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DdsOptions {
    /// Discovery range (default: [`DiscoveryRange::Localhost`]).
    pub discovery: DiscoveryRange,
}

impl DdsOptions {
    /// Applies `ROS_AUTOMATIC_DISCOVERY_RANGE` (`LOCALHOST`, `SUBNET`, `OFF` → localhost,
    /// `SYSTEM_DEFAULT` → keep) and the older `ROS_LOCALHOST_ONLY` (`1` → localhost,
    /// `0` → subnet), the former winning, from `get` (e.g. `|k| std::env::var(k).ok()`).
    pub fn with_env(
        mut self,
        get: impl Fn(&str) -> Option<String>,
    ) -> Result<Self, TransportError> {
        if let Some(v) = get("ROS_LOCALHOST_ONLY").filter(|v| !v.is_empty()) {
            self.discovery = match v.trim() {
                "1" => DiscoveryRange::Localhost,
                "0" => DiscoveryRange::Subnet,
                _ => {
                    return Err(TransportError::Environment {
                        variable: "ROS_LOCALHOST_ONLY",
                        value: v,
                        reason: "must be 0 or 1".into(),
                    });
                }
            };
        }
        if let Some(v) = get("ROS_AUTOMATIC_DISCOVERY_RANGE").filter(|v| !v.is_empty()) {
            self.discovery = match v.trim() {
                "LOCALHOST" | "OFF" => DiscoveryRange::Localhost,
                "SUBNET" => DiscoveryRange::Subnet,
                "SYSTEM_DEFAULT" => self.discovery,
                _ => {
                    return Err(TransportError::Environment {
                        variable: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                        value: v,
                        reason: "must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT".into(),
                    });
                }
            };
        }
        Ok(self)
    }
}

/// The ROS 2 QoS profile of a [`QosKind`].
pub fn qos_profile(kind: QosKind) -> QosProfile {
    QosProfile {
        reliability: if kind.is_reliable() {
            Reliability::Reliable {
                when_full: WhenFull::DEFAULT,
            }
        } else {
            Reliability::BestEffort
        },
        durability: if kind.is_transient_local() {
            Durability::TransientLocal
        } else {
            Durability::Volatile
        },
        history: History::KeepLast {
            depth: kind.depth(),
        },
        deadline: None,
        lifespan: None,
        liveliness: Liveliness::Automatic,
        liveliness_lease: None,
    }
}

fn message_type_name(type_name: &str) -> MessageTypeName {
    let package = type_name.split('/').next().unwrap_or_default();
    let name = type_name.rsplit('/').next().unwrap_or_default();
    MessageTypeName::new(package, name)
}

fn dds_error(context: impl Into<String>, e: impl std::fmt::Display) -> TransportError {
    TransportError::Dds {
        context: context.into(),
        reason: e.to_string(),
    }
}

struct TopicWriter {
    type_name: &'static str,
    publisher: Box<dyn Any + Send>,
}

/// A ROS 2 node on DDS.
pub struct DdsTransport {
    context: Context,
    node: Node,
    identity: NodeIdentity,
    writers: HashMap<String, TopicWriter>,
    tasks: Vec<JoinHandle<()>>,
    // Kept so that the raw readers stay matched.
    subscribers: Vec<rustdds::Subscriber>,
    listed_subscriptions: Vec<Subscription<WindField>>,
    dropped: Arc<AtomicU64>,
}

impl DdsTransport {
    /// Builds the participant and the node (without ros2-client's spinner). Must run inside a tokio
    /// runtime.
    pub fn open(identity: NodeIdentity, options: &DdsOptions) -> Result<Self, TransportError> {
        let context = Self::context(identity.domain_id, options)?;
        Self::on_context(context, identity)
    }

    /// One participant (a ROS 2 context) on `domain_id`, for one node or a fleet of them.
    pub fn context(domain_id: u16, options: &DdsOptions) -> Result<Context, TransportError> {
        let mut builder = DomainParticipantBuilder::new(domain_id);
        if options.discovery == DiscoveryRange::Localhost {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .map_err(|e| dds_error(format!("participant on domain {domain_id}"), e))?;
        Context::from_domain_participant(participant).map_err(|e| dds_error("ROS 2 context", e))
    }

    /// A node on an existing context (the fleet's one participant).
    pub fn on_context(context: Context, identity: NodeIdentity) -> Result<Self, TransportError> {
        let node_name = NodeName::new(&identity.namespace, &identity.name)
            .map_err(|e| dds_error(format!("node name {}", identity.fully_qualified_name()), e))?;
        // No spinner: ros2-client's spinner subscribes `/clock` as `builtin_interfaces/Time`,
        // a second type beside the `rosgraph_msgs/msg/Clock` this node publishes there (every
        // peer then logs an inconsistent topic). What it would add, parameter services and
        // graph events, the node does not use; discovery and ros_discovery_info work without.
        let node = context
            .new_node(
                node_name,
                NodeOptions::new()
                    .enable_rosout(true)
                    .start_parameter_services(false),
            )
            .map_err(|e| dds_error(format!("node {}", identity.fully_qualified_name()), e))?;
        Ok(Self {
            context,
            node,
            identity,
            writers: HashMap::new(),
            tasks: Vec::new(),
            subscribers: Vec::new(),
            listed_subscriptions: Vec::new(),
            dropped: Arc::new(AtomicU64::new(0)),
        })
    }

    fn topic<M: RosMessage>(
        &mut self,
        fq_topic: &str,
        qos: QosKind,
    ) -> Result<rustdds::Topic, TransportError> {
        let name = Name::parse(fq_topic).map_err(|e| TransportError::Topic {
            topic: fq_topic.to_owned(),
            reason: format!("{e:?}"),
        })?;
        self.node
            .create_topic(&name, message_type_name(M::TYPE_NAME), &qos_profile(qos))
            .map_err(|e| dds_error(format!("topic {fq_topic}"), e))
    }

    /// Stops the readers and drops the node (its writers unregister).
    pub fn close(self) {
        for task in &self.tasks {
            task.abort();
        }
        drop(self.writers);
        drop(self.subscribers);
        drop(self.listed_subscriptions);
        drop(self.node);
        drop(self.context);
    }
}

impl Transport for DdsTransport {
    fn kind(&self) -> TransportKind {
        TransportKind::Dds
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
        let dds_topic = self.topic::<M>(&topic, qos)?;
        let publisher: Publisher<M> = self
            .node
            .create_publisher(&dds_topic, Some(qos_profile(qos)))
            .map_err(|e| dds_error(format!("publisher on {topic}"), e))?;
        self.writers.insert(
            topic,
            TopicWriter {
                type_name: M::TYPE_NAME,
                publisher: Box::new(publisher),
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
        let writer = &self.writers[&resolved];
        let publisher = writer
            .publisher
            .downcast_ref::<Publisher<M>>()
            .expect("advertise checked the type");
        publisher
            .publish(message.clone())
            .map_err(|e| dds_error(format!("publish on {resolved}"), format!("{e:?}")))
    }

    fn subscribe_wind(
        &mut self,
        topic: &str,
        sink: mpsc::Sender<WindInput>,
    ) -> Result<(), TransportError> {
        let topic = self.identity.resolve_topic(topic)?;
        let qos = qos_profile(QosKind::Reliable);
        let dds_topic = self.topic::<WindField>(&topic, QosKind::Reliable)?;
        let policies: rustdds::QosPolicies = (&qos).into();
        // A raw reader, so that the node sees the bytes as received and decodes them itself.
        let subscriber = self
            .context
            .domain_participant()
            .create_subscriber(&policies)
            .map_err(|e| dds_error(format!("subscriber for {topic}"), e))?;
        let reader = subscriber
            .create_datareader_no_key::<RawCdr, RawCdrAdapter>(&dds_topic, Some(policies))
            .map_err(|e| dds_error(format!("reader on {topic}"), e))?;
        // A typed subscription too, never read, only so that the node lists it in
        // ros_discovery_info (`ros2 node info`); its keep-last history never blocks writers.
        let listed: Subscription<WindField> = self
            .node
            .create_subscription(&dds_topic, Some(qos))
            .map_err(|e| dds_error(format!("subscription on {topic}"), e))?;
        self.listed_subscriptions.push(listed);
        let dropped = self.dropped.clone();
        let task = tokio::spawn(async move {
            let mut samples = reader.async_sample_stream();
            let mut gaps = SequenceGaps::default();
            while let Some(sample) = samples.next().await {
                match sample {
                    Ok(s) => {
                        let id = s.sample_info().sample_identity();
                        let lost = gaps.lost_before(id.writer_guid, id.sequence_number.into());
                        if lost > 0 {
                            dropped.fetch_add(lost, Ordering::Relaxed);
                        }
                        let input = WindInput::new(TransportKind::Dds, &topic, s.into_value().0);
                        if sink.try_send(input).is_err() {
                            dropped.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    Err(e) => tracing::warn!("DDS reader on {topic}: {e:?}"),
                }
            }
        });
        self.tasks.push(task);
        self.subscribers.push(subscriber);
        Ok(())
    }

    fn dropped_wind_inputs(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }
}

/// Samples DDS lost before they reached the node, from the gaps in each writer's sequence
/// numbers: a best-effort writer's lost datagrams, a keep-last history that overwrote samples
/// before they were read. rustdds reports no sample-lost status, and without this count such
/// losses would vanish from the node's accounting (applied + rejected + dropped = received).
/// Counting starts at each writer's first sample seen: what a writer sent before it matched
/// the reader never was sent to the node.
#[derive(Default)]
struct SequenceGaps {
    last: HashMap<rustdds::GUID, i64>,
}

impl SequenceGaps {
    /// Samples of `writer` missing between its previous sample and this one, `sequence`.
    fn lost_before(&mut self, writer: rustdds::GUID, sequence: i64) -> u64 {
        match self.last.insert(writer, sequence) {
            Some(previous) if sequence > previous => (sequence - previous - 1) as u64,
            // A repeat or an earlier sample (a writer that restarted its numbering) loses
            // nothing; the newer numbering is followed from here.
            _ => 0,
        }
    }
}

/// A sample's CDR bytes with the encapsulation header put back.
struct RawCdr(Vec<u8>);

struct RawCdrAdapter;

#[derive(Clone)]
struct RawDecoder;

impl no_key::DeserializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = Infallible;
    type Decoded = RawCdr;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }

    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl no_key::DefaultDecoder<RawCdr> for RawCdrAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl<'de> no_key::Decode<'de, RawCdr> for RawDecoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawCdr, Infallible> {
        let mut bytes = Vec::with_capacity(input.len() + 4);
        bytes.extend_from_slice(&encoding.to_bytes());
        bytes.extend_from_slice(&[0, 0]);
        bytes.extend_from_slice(input);
        Ok(RawCdr(bytes))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discovery_range_from_environment() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        let d = DdsOptions::default();
        assert_eq!(
            d.clone().with_env(env(&[])).unwrap().discovery,
            DiscoveryRange::Localhost
        );
        assert_eq!(
            d.clone()
                .with_env(env(&[("ROS_LOCALHOST_ONLY", "0")]))
                .unwrap()
                .discovery,
            DiscoveryRange::Subnet
        );
        assert_eq!(
            d.clone()
                .with_env(env(&[
                    ("ROS_LOCALHOST_ONLY", "0"),
                    ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
                ]))
                .unwrap()
                .discovery,
            DiscoveryRange::Localhost
        );
        let e = d
            .with_env(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "WIDE")]))
            .unwrap_err();
        assert!(
            e.to_string().contains("ROS_AUTOMATIC_DISCOVERY_RANGE=WIDE"),
            "{e}"
        );
    }

    #[test]
    fn sequence_gaps_count_the_samples_missing_per_writer() {
        let (a, b) = (
            rustdds::GUID::from_bytes([1; 16]),
            rustdds::GUID::from_bytes([2; 16]),
        );
        let mut gaps = SequenceGaps::default();
        assert_eq!(
            gaps.lost_before(a, 5),
            0,
            "the first sample seen starts the count"
        );
        assert_eq!(gaps.lost_before(a, 6), 0);
        assert_eq!(gaps.lost_before(b, 1), 0);
        assert_eq!(gaps.lost_before(a, 10), 3);
        assert_eq!(gaps.lost_before(b, 3), 1);
        assert_eq!(gaps.lost_before(a, 10), 0, "a repeat");
        assert_eq!(gaps.lost_before(a, 2), 0, "a writer that started again");
        assert_eq!(gaps.lost_before(a, 4), 1);
    }

    #[test]
    fn qos_profiles_are_what_ros_users_expect() {
        let r = qos_profile(QosKind::Reliable);
        assert!(matches!(r.reliability, Reliability::Reliable { .. }));
        assert_eq!(r.history, History::KeepLast { depth: 10 });
        assert_eq!(
            qos_profile(QosKind::SensorData).reliability,
            Reliability::BestEffort
        );
        assert_eq!(
            qos_profile(QosKind::Clock).history,
            History::KeepLast { depth: 1 }
        );
    }
}
