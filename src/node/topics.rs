//! The node's topics: names, types, QoS, and how each twin output becomes messages on them.

use std::collections::BTreeMap;

use crate::msg::RosMessage;
use crate::msg::rosgraph_msgs::Clock;
use crate::msg::sensor_msgs::{FluidPressure, Imu, NavSatFix, RelativeHumidity, Temperature};
use crate::msg::tf2_msgs::TFMessage;
use crate::msg::visualization_msgs::MarkerArray;
use crate::msg::{
    FlightEvent, FlightState, FrameTruth, LandingPrediction, Rs41Frame, Telemetry, WindField,
};
use crate::node::messages as m;
use crate::node::scene;
use crate::record::ChannelSpec;
use crate::transport::QosKind;
use crate::twin::Output;

/// Every topic the node publishes or records. Relative names resolve under the node's
/// namespace (default `/radiosonde`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Topic {
    /// `telemetry`: what the sonde transmits each frame.
    Telemetry,
    /// `fix`: the GPS solution.
    Fix,
    /// `imu`: the radio's specific force, angular velocity, orientation.
    Imu,
    /// `pressure`.
    Pressure,
    /// `temperature`.
    Temperature,
    /// `humidity`.
    Humidity,
    /// `downlink`: the RS41 frame bytes.
    Downlink,
    /// `state`: the ground truth.
    State,
    /// `events`.
    Events,
    /// `/clock`.
    Clock,
    /// `/tf`: the bodies and line nodes of the train in the launch frame.
    Tf,
    /// `/tf_static`: the launch frame in the map frame (latched).
    TfStatic,
    /// `markers`: the train and its track, for a 3D view.
    Markers,
    /// `wind_field` (subscribed; recorded as received).
    WindField,
    /// `wind_field/rejected` (recorded only): wind fields that failed validation. Bytes that
    /// do not decode cannot be stored as a `WindField`; they are counted and reported as events.
    WindFieldRejected,
    /// `frame_truth`: per frame, the radio's true acceleration peak, limit flag and time above
    /// the limit for both quantities (ground truth for scoring flaggers; never in the downlink).
    FrameTruth,
    /// `prediction`: where the sonde will burst and land, from an ensemble started at the
    /// flight's state every `prediction.interval_s` and at burst ([`crate::node::prediction`]).
    Prediction,
}

impl Topic {
    /// All topics, in a fixed order (the recording's channel order).
    pub const ALL: [Topic; 17] = [
        Topic::Telemetry,
        Topic::Fix,
        Topic::Imu,
        Topic::Pressure,
        Topic::Temperature,
        Topic::Humidity,
        Topic::Downlink,
        Topic::State,
        Topic::Events,
        Topic::Clock,
        Topic::WindField,
        Topic::WindFieldRejected,
        Topic::Tf,
        Topic::TfStatic,
        Topic::Markers,
        Topic::FrameTruth,
        Topic::Prediction,
    ];

    /// The name as declared (relative unless it starts with `/`).
    pub fn name(self) -> &'static str {
        match self {
            Topic::Telemetry => "telemetry",
            Topic::Fix => "fix",
            Topic::Imu => "imu",
            Topic::Pressure => "pressure",
            Topic::Temperature => "temperature",
            Topic::Humidity => "humidity",
            Topic::Downlink => "downlink",
            Topic::State => "state",
            Topic::Events => "events",
            Topic::Clock => "/clock",
            Topic::Tf => "/tf",
            Topic::TfStatic => "/tf_static",
            Topic::Markers => "markers",
            Topic::WindField => "wind_field",
            Topic::WindFieldRejected => "wind_field/rejected",
            Topic::FrameTruth => "frame_truth",
            Topic::Prediction => "prediction",
        }
    }

    /// The QoS ROS 2 users expect on it.
    pub fn qos(self) -> QosKind {
        match self {
            Topic::Telemetry
            | Topic::Downlink
            | Topic::Events
            | Topic::WindField
            | Topic::WindFieldRejected
            | Topic::FrameTruth
            | Topic::Prediction => QosKind::Reliable,
            Topic::Clock => QosKind::Clock,
            Topic::TfStatic => QosKind::Latched,
            Topic::Tf | Topic::Markers => QosKind::Reliable,
            _ => QosKind::SensorData,
        }
    }

    /// `pkg/msg/Type`.
    pub fn type_name(self) -> &'static str {
        match self {
            Topic::Telemetry => Telemetry::TYPE_NAME,
            Topic::Fix => NavSatFix::TYPE_NAME,
            Topic::Imu => Imu::TYPE_NAME,
            Topic::Pressure => FluidPressure::TYPE_NAME,
            Topic::Temperature => Temperature::TYPE_NAME,
            Topic::Humidity => RelativeHumidity::TYPE_NAME,
            Topic::Downlink => Rs41Frame::TYPE_NAME,
            Topic::State => FlightState::TYPE_NAME,
            Topic::Events => FlightEvent::TYPE_NAME,
            Topic::Clock => Clock::TYPE_NAME,
            Topic::Tf | Topic::TfStatic => TFMessage::TYPE_NAME,
            Topic::Markers => MarkerArray::TYPE_NAME,
            Topic::WindField | Topic::WindFieldRejected => WindField::TYPE_NAME,
            Topic::FrameTruth => FrameTruth::TYPE_NAME,
            Topic::Prediction => LandingPrediction::TYPE_NAME,
        }
    }

    /// The recording channel of this topic under its resolved name.
    pub fn channel_spec(self, resolved_name: &str) -> ChannelSpec {
        let registry = crate::msg::Registry::project();
        let type_name = self.type_name();
        ChannelSpec {
            topic: resolved_name.to_owned(),
            schema_name: type_name.to_owned(),
            schema_text: registry
                .schema_text(type_name)
                .expect("every topic type is in msg/"),
            metadata: BTreeMap::from([
                (
                    "offered_qos_profiles".to_owned(),
                    self.qos().offered_qos_profiles_yaml(),
                ),
                (
                    "topic_type_hash".to_owned(),
                    registry
                        .type_hash(type_name)
                        .expect("every topic type is in msg/"),
                ),
            ]),
        }
    }

    /// Index in [`Topic::ALL`].
    pub fn index(self) -> usize {
        Topic::ALL.iter().position(|t| *t == self).expect("in ALL")
    }
}

/// Where messages go: the transports, the recorder, a test.
pub trait MessageSink {
    /// Takes one message for `topic`, stamped `stamp_ns` (simulation time as UTC ns).
    fn put<M: RosMessage>(&mut self, topic: Topic, stamp_ns: i64, message: &M);
}

/// Turns one twin output into its messages. State samples also tick `/clock` and move the
/// scene (`/tf`, `markers`); the launch sends `/tf_static`.
pub fn emit(output: &Output, launch_utc_ns: i64, sink: &mut impl MessageSink) {
    let t_s = output.t_s();
    let ns = m::sim_utc_ns(launch_utc_ns, t_s);
    let stamp = m::stamp(launch_utc_ns, t_s);
    match output {
        Output::State(s) => {
            sink.put(Topic::Clock, ns, &m::clock(stamp));
            sink.put(Topic::State, ns, &m::flight_state(s, stamp));
            sink.put(Topic::Imu, ns, &m::imu(s, stamp));
            sink.put(Topic::Tf, ns, &scene::tf(s, stamp));
            sink.put(Topic::Markers, ns, &scene::markers(s, stamp));
        }
        Output::Frame(f) => {
            sink.put(Topic::Telemetry, ns, &m::telemetry(f, stamp));
            sink.put(Topic::Fix, ns, &m::nav_sat_fix(f, stamp));
            if let Some(p) = m::pressure(f, stamp) {
                sink.put(Topic::Pressure, ns, &p);
            }
            sink.put(Topic::Temperature, ns, &m::temperature(f, stamp));
            sink.put(Topic::Humidity, ns, &m::humidity(f, stamp));
            sink.put(Topic::Downlink, ns, &m::rs41_frame(f, stamp));
            sink.put(Topic::FrameTruth, ns, &m::frame_truth(f, stamp));
        }
        Output::Event { event, .. } => {
            if matches!(event, crate::twin::Event::Launch) {
                sink.put(Topic::TfStatic, ns, &scene::tf_static(stamp));
            }
            sink.put(Topic::Events, ns, &m::flight_event(event, stamp))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_schema_and_hash() {
        for t in Topic::ALL {
            let spec = t.channel_spec(&format!("/radiosonde/{}", t.name()));
            assert!(spec.schema_text.contains('\n'), "{t:?}");
            assert!(
                spec.metadata["topic_type_hash"].starts_with("RIHS01_"),
                "{t:?}"
            );
            assert_eq!(Topic::ALL[t.index()], t);
        }
    }
}
