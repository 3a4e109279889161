//! Transports: DDS (ros2-client) and Zenoh (rmw_zenoh format) behind one publishing trait.
//!
//! The node publishes every [`RosMessage`] through [`Transport::publish`] with a [`QosKind`];
//! wind fields arrive from both transports as [`WindInput`]s on one channel, decoded or with
//! the reason they did not decode.

pub mod dds;
pub mod ros_args;
pub mod zenoh;

use thiserror::Error;
use tokio::sync::mpsc;

use crate::msg::{CdrError, RosMessage, WindField};
pub use ros_args::{NodeIdentity, RosArgs, RosArgsError};

/// The QoS profiles ROS 2 users expect for each kind of topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum QosKind {
    /// Reliable, volatile, keep last 10 (rclcpp's default): telemetry, events, downlink.
    Reliable,
    /// Best effort, volatile, keep last 5 (`SensorDataQoS`): sensors and state.
    SensorData,
    /// Best effort, volatile, keep last 1 (`ClockQoS`): `/clock`.
    Clock,
    /// Reliable, transient local, keep last 1 (tf2's static broadcaster): `/tf_static`, so
    /// that a late subscriber still gets the transforms sent once.
    Latched,
}

impl QosKind {
    /// History depth.
    pub fn depth(self) -> usize {
        match self {
            Self::Reliable => 10,
            Self::SensorData => 5,
            Self::Clock | Self::Latched => 1,
        }
    }

    /// Whether the profile is reliable (else best effort).
    pub fn is_reliable(self) -> bool {
        matches!(self, Self::Reliable | Self::Latched)
    }

    /// Whether late subscribers get the last samples (transient local), else volatile.
    pub fn is_transient_local(self) -> bool {
        matches!(self, Self::Latched)
    }

    /// The QoS part of an rmw_zenoh liveliness token: only what differs from reliable /
    /// volatile / keep-last, depth always written.
    pub fn rmw_zenoh_string(self) -> String {
        let rel = if self.is_reliable() { "" } else { "2" };
        let dur = if self.is_transient_local() { "1" } else { "" };
        format!("{rel}:{dur}:,{}:,:,:,,", self.depth())
    }

    /// The `offered_qos_profiles` channel metadata of a ROS 2 MCAP recording (rosbag2's YAML).
    pub fn offered_qos_profiles_yaml(self) -> String {
        let reliability = if self.is_reliable() {
            "reliable"
        } else {
            "best_effort"
        };
        let durability = if self.is_transient_local() {
            "transient_local"
        } else {
            "volatile"
        };
        format!(
            "- history: keep_last\n  depth: {}\n  reliability: {reliability}\n  durability: {durability}\n  \
             deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
             nsec: 854775807\n  liveliness: automatic\n  liveliness_lease_duration:\n    sec: 9223372036\n    \
             nsec: 854775807\n  avoid_ros_namespace_conventions: false\n",
            self.depth()
        )
    }
}

/// Which transport something came through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TransportKind {
    Dds,
    Zenoh,
}

impl std::fmt::Display for TransportKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Dds => "dds",
            Self::Zenoh => "zenoh",
        })
    }
}

/// One wind-field message as received: the bytes, and what they decoded to.
#[derive(Debug, Clone)]
pub struct WindInput {
    pub transport: TransportKind,
    /// Fully qualified topic it arrived on.
    pub topic: String,
    /// The CDR bytes with their encapsulation header, as received.
    pub bytes: Vec<u8>,
    /// The decoded field (not yet validated: see [`WindField::validate`]), or why the bytes
    /// do not decode.
    pub decoded: Result<WindField, CdrError>,
}

impl WindInput {
    /// Decodes `bytes`, unless they exceed [`WindField::MAX_MESSAGE_BYTES`]: then they are
    /// neither decoded nor kept, only their length is reported.
    pub fn new(transport: TransportKind, topic: &str, mut bytes: Vec<u8>) -> Self {
        let decoded = if bytes.len() > WindField::MAX_MESSAGE_BYTES {
            let len = bytes.len();
            bytes = Vec::new();
            Err(CdrError::TooLarge {
                type_name: WindField::TYPE_NAME.to_owned(),
                len,
                bound: WindField::MAX_MESSAGE_BYTES,
            })
        } else {
            WindField::from_cdr(&bytes)
        };
        Self {
            transport,
            topic: topic.to_owned(),
            bytes,
            decoded,
        }
    }
}

/// A transport failure, naming the topic or the setting involved.
#[derive(Debug, Error)]
pub enum TransportError {
    #[error("zenoh: {context}: {reason}")]
    Zenoh { context: String, reason: String },
    #[error("dds: {context}: {reason}")]
    Dds { context: String, reason: String },
    #[error("topic `{topic}`: {reason}")]
    Topic { topic: String, reason: String },
    #[error("topic `{topic}` is advertised as {advertised}, not {requested}")]
    TypeMismatch {
        topic: String,
        advertised: String,
        requested: String,
    },
    #[error("{variable}={value}: {reason}")]
    Environment {
        variable: &'static str,
        value: String,
        reason: String,
    },
}

/// Whether `topic` already has a writer: `Ok(true)` when of the requested type, an error
/// naming both types when of another (one topic, one type, as ROS 2 requires).
pub(crate) fn already_advertised(
    topic: &str,
    advertised: Option<&'static str>,
    requested: &'static str,
) -> Result<bool, TransportError> {
    match advertised {
        None => Ok(false),
        Some(t) if t == requested => Ok(true),
        Some(t) => Err(TransportError::TypeMismatch {
            topic: topic.to_owned(),
            advertised: t.into(),
            requested: requested.into(),
        }),
    }
}

/// What the node needs of a middleware. Publishing is synchronous and never blocks for long:
/// reliable writers keep the last 10 samples rather than wait for slow readers.
pub trait Transport {
    /// Which transport this is.
    fn kind(&self) -> TransportKind;

    /// Declares a publisher of `M` on `topic` (relative names resolve under the node's
    /// namespace; remappings apply). Idempotent; [`Self::publish`] calls it when needed.
    fn advertise<M: RosMessage>(&mut self, topic: &str, qos: QosKind)
    -> Result<(), TransportError>;

    /// Publishes `message` on `topic`.
    fn publish<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosKind,
        message: &M,
    ) -> Result<(), TransportError>;

    /// Subscribes to wind fields on `topic` (reliable, keep last 10); every message received
    /// goes to `sink` (dropped with a count when the channel is full).
    fn subscribe_wind(
        &mut self,
        topic: &str,
        sink: mpsc::Sender<WindInput>,
    ) -> Result<(), TransportError>;

    /// Wind messages dropped because the sink was full, and those the transport lost before
    /// they reached the node (DDS: gaps in a writer's sequence numbers).
    fn dropped_wind_inputs(&self) -> u64;
}

/// Both transports, each optional; publishing goes to every one that is on. A failure of one
/// does not stop the other: the first error is returned after both were tried.
#[derive(Default)]
pub struct Transports {
    pub dds: Option<dds::DdsTransport>,
    pub zenoh: Option<zenoh::ZenohTransport>,
}

impl Transports {
    /// Closes Zenoh first (its liveliness tokens vanish at once), then DDS.
    pub async fn close(self) -> Result<(), TransportError> {
        let zenoh = match self.zenoh {
            Some(z) => z.close().await,
            None => Ok(()),
        };
        if let Some(d) = self.dds {
            d.close();
        }
        zenoh
    }

    fn each(
        &mut self,
        mut dds_op: impl FnMut(&mut dds::DdsTransport) -> Result<(), TransportError>,
        mut zenoh_op: impl FnMut(&mut zenoh::ZenohTransport) -> Result<(), TransportError>,
    ) -> Result<(), TransportError> {
        let a = self.dds.as_mut().map_or(Ok(()), &mut dds_op);
        let b = self.zenoh.as_mut().map_or(Ok(()), &mut zenoh_op);
        a.and(b)
    }
}

impl Transport for Transports {
    fn kind(&self) -> TransportKind {
        // The fan-out has no single kind; it reports the first that is on.
        if self.dds.is_some() {
            TransportKind::Dds
        } else {
            TransportKind::Zenoh
        }
    }

    fn advertise<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosKind,
    ) -> Result<(), TransportError> {
        self.each(
            |d| d.advertise::<M>(topic, qos),
            |z| z.advertise::<M>(topic, qos),
        )
    }

    fn publish<M: RosMessage>(
        &mut self,
        topic: &str,
        qos: QosKind,
        message: &M,
    ) -> Result<(), TransportError> {
        self.each(
            |d| d.publish(topic, qos, message),
            |z| z.publish(topic, qos, message),
        )
    }

    fn subscribe_wind(
        &mut self,
        topic: &str,
        sink: mpsc::Sender<WindInput>,
    ) -> Result<(), TransportError> {
        self.each(
            |d| d.subscribe_wind(topic, sink.clone()),
            |z| z.subscribe_wind(topic, sink.clone()),
        )
    }

    fn dropped_wind_inputs(&self) -> u64 {
        self.dds.as_ref().map_or(0, |d| d.dropped_wind_inputs())
            + self.zenoh.as_ref().map_or(0, |z| z.dropped_wind_inputs())
    }
}

#[cfg(test)]
mod tests {
    use super::QosKind;

    #[test]
    fn rmw_zenoh_qos_strings() {
        assert_eq!(QosKind::Reliable.rmw_zenoh_string(), "::,10:,:,:,,");
        assert_eq!(QosKind::Clock.rmw_zenoh_string(), "2::,1:,:,:,,");
        assert_eq!(QosKind::SensorData.rmw_zenoh_string(), "2::,5:,:,:,,");
        assert_eq!(QosKind::Latched.rmw_zenoh_string(), ":1:,1:,:,:,,");
    }

    #[test]
    fn offered_qos_profiles_is_a_rosbag2_yaml_list() {
        let yaml: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(&QosKind::SensorData.offered_qos_profiles_yaml()).unwrap();
        let profile = &yaml[0];
        assert_eq!(profile["depth"], serde_yaml_ng::Value::from(5));
        assert_eq!(
            profile["reliability"],
            serde_yaml_ng::Value::from("best_effort")
        );
        assert_eq!(profile["history"], serde_yaml_ng::Value::from("keep_last"));
        assert_eq!(
            profile["liveliness_lease_duration"]["nsec"],
            serde_yaml_ng::Value::from(854_775_807)
        );
        assert_eq!(profile.as_mapping().unwrap().len(), 9);
    }
}
