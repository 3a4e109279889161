//! Replaying a recording: every message republished on the transports at its original
//! spacing scaled by a speed factor, RS41 frames decoded again for the ground-station UDP
//! feeds, and optionally every time moved so that the recording seems to happen now.
//!
//! Pacing keeps one origin: message `i` is due at `start + (log_i − log_0) / speed`, so a late
//! wake-up never shifts the messages after it. Shifting time rewrites header stamps, `/clock`,
//! the telemetry's GPS time and, inside each frame, the GPSINFO week and time of week with
//! its block CRC and the Reed–Solomon parity, so decoders accept the frames as new.

use std::collections::BTreeMap;
use std::time::Duration;

use crate::downlink::decoder::{GpsInfo, Rs41Decoder};
use crate::downlink::{layout, reed_solomon};
use crate::msg::builtin_interfaces::Time;
use crate::msg::rosgraph_msgs::Clock;
use crate::msg::sensor_msgs::{FluidPressure, Imu, NavSatFix, RelativeHumidity, Temperature};
use crate::msg::{CdrError, FlightEvent, FlightState, RosMessage, Rs41Frame, Telemetry, WindField};
use crate::node::topics::Topic;
use crate::output::udp::GroundStationFeeds;
use crate::record::reader::{ChannelInfo, Recording};
use crate::transport::{QosKind, Transport, TransportError};

/// Milliseconds in a GPS week.
const WEEK_MS: i64 = 7 * 86_400 * 1000;

/// How fast to replay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// This many seconds of recording per second of wall time.
    Factor(f64),
    /// As fast as possible.
    Max,
}

const MIN_FACTOR: f64 = crate::node::pacing::Speed::MIN_FACTOR;
const MAX_FACTOR: f64 = crate::node::pacing::Speed::MAX_FACTOR;

impl std::str::FromStr for Speed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            // The node's bounds: smaller factors put due times beyond what a clock holds.
            Ok(x) if (MIN_FACTOR..=MAX_FACTOR).contains(&x) => Ok(Speed::Factor(x)),
            _ => Err(format!(
                "speed `{s}`: expected a factor within [{MIN_FACTOR}, {MAX_FACTOR}] (e.g. 1, 10, 0.5) or `max`"
            )),
        }
    }
}

/// Options of a replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayOptions {
    /// Pace (default: `Factor(1.0)`, the original timing).
    pub speed: Speed,
    /// Topics to replay, by full name (`/radiosonde/telemetry`) or by the node's name for it
    /// (`telemetry`); empty: everything the node published (default), i.e. all but the
    /// received wind fields.
    pub topics: Vec<String>,
    /// Move every time so the first message is at the wall-clock time replay starts
    /// (default: false, times as recorded).
    pub shift_to_now: bool,
    /// Start over when the end is reached, times moving on by the recording's length plus
    /// one second per round (default: false).
    pub looped: bool,
    /// Wall time given to discovery before the first message, so that subscribers are
    /// matched (default: 1 s).
    pub warmup: Duration,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            speed: Speed::Factor(1.0),
            topics: Vec::new(),
            shift_to_now: false,
            looped: false,
            warmup: Duration::from_secs(1),
        }
    }
}

/// Why a message could not be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The schema is not one of the project's types.
    #[error("topic {topic}: schema `{schema}` is not a type sondetwin can republish")]
    UnknownSchema {
        /// Topic.
        topic: String,
        /// Schema name.
        schema: String,
    },
    /// The bytes do not decode as the schema.
    #[error("topic {topic}: message logged at {log_time_ns} ns does not decode: {source}")]
    Decode {
        /// Topic.
        topic: String,
        /// Log time.
        log_time_ns: u64,
        /// Cause.
        source: CdrError,
    },
    /// An RS41 frame's GPS time could not be rewritten.
    #[error("RS41 frame {frame}: {reason}")]
    Frame {
        /// Frame number.
        frame: u32,
        /// What is wrong.
        reason: String,
    },
}

/// Moves the GPS week and time of week of a descrambled RS41 frame by `delta_ms`, then
/// rewrites the GPSINFO CRC and the Reed–Solomon parity.
pub fn shift_frame_gps_time(frame: &mut [u8], delta_ms: i64) -> Result<(), String> {
    let block = layout::blocks(frame)
        .into_iter()
        .find(|b| b.id == layout::ID_GPSINFO)
        .ok_or("no GPSINFO block")?;
    if !block.crc_ok {
        return Err("the GPSINFO block fails its CRC".into());
    }
    let at = block.at + 2;
    let mut info = GpsInfo::parse(block.data).ok_or("GPSINFO block too short")?;
    let total_ms = i64::from(info.time.week) * WEEK_MS + i64::from(info.time.tow_ms) + delta_ms;
    let week = total_ms.div_euclid(WEEK_MS);
    if !(0..=i64::from(u16::MAX)).contains(&week) {
        return Err(format!("shifted GPS week {week} is out of range"));
    }
    info.time.week = week as u16;
    info.time.tow_ms = total_ms.rem_euclid(WEEK_MS) as u32;
    let data = info.to_bytes();
    frame[at..at + data.len()].copy_from_slice(&data);
    let crc = crate::downlink::crc16::crc16(&data);
    frame[at + data.len()..at + data.len() + 2].copy_from_slice(&crc.to_le_bytes());
    reed_solomon::write_parity(frame).map_err(|e| e.to_string())
}

fn shift(t: &mut Time, delta_ns: i64) {
    *t = Time::from_nanos(t.as_nanos() + delta_ns);
}

macro_rules! any_message {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// A recorded message decoded into its Rust type, so it can be retimed and published.
        #[derive(Debug, Clone, PartialEq)]
        pub enum AnyMessage {
            $(
                #[doc = concat!("`", stringify!($ty), "`.")]
                $variant($ty),
            )*
        }

        impl AnyMessage {
            /// Decodes CDR bytes of the type named `schema` (`pkg/msg/Type`); `None` for a
            /// type the project does not have.
            pub fn decode(schema: &str, cdr: &[u8]) -> Option<Result<Self, CdrError>> {
                $(
                    if schema == <$ty>::TYPE_NAME {
                        return Some(<$ty>::from_cdr(cdr).map(AnyMessage::$variant));
                    }
                )*
                None
            }

            /// CDR bytes with the encapsulation header.
            pub fn to_cdr(&self) -> Vec<u8> {
                match self {
                    $(AnyMessage::$variant(m) => m.to_cdr(),)*
                }
            }

            /// Publishes on `topic` with `qos`.
            pub fn publish(
                &self,
                transport: &mut impl Transport,
                topic: &str,
                qos: QosKind,
            ) -> Result<(), TransportError> {
                match self {
                    $(AnyMessage::$variant(m) => transport.publish(topic, qos, m),)*
                }
            }
        }
    };
}

any_message!(
    Telemetry(Telemetry),
    NavSatFix(NavSatFix),
    Imu(Imu),
    FluidPressure(FluidPressure),
    Temperature(Temperature),
    RelativeHumidity(RelativeHumidity),
    Rs41Frame(Rs41Frame),
    FlightState(FlightState),
    FlightEvent(FlightEvent),
    Clock(Clock),
    WindField(WindField),
    TFMessage(crate::msg::tf2_msgs::TFMessage),
    MarkerArray(crate::msg::visualization_msgs::MarkerArray),
    FrameTruth(crate::msg::FrameTruth),
);

impl AnyMessage {
    /// Moves every time the message carries by `delta_ns` (rounded to whole milliseconds
    /// for the GPS time inside RS41 frames).
    pub fn shift_time(&mut self, delta_ns: i64) -> Result<(), String> {
        match self {
            AnyMessage::Telemetry(m) => {
                shift(&mut m.header.stamp, delta_ns);
                shift(&mut m.gps_time, delta_ns);
            }
            AnyMessage::NavSatFix(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::Imu(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::FluidPressure(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::Temperature(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::RelativeHumidity(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::Rs41Frame(m) => {
                shift(&mut m.header.stamp, delta_ns);
                let delta_ms = (delta_ns as f64 / 1e6).round() as i64;
                shift_frame_gps_time(&mut m.data, delta_ms)?;
            }
            AnyMessage::FlightState(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::FlightEvent(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::Clock(m) => shift(&mut m.clock, delta_ns),
            AnyMessage::WindField(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::FrameTruth(m) => shift(&mut m.header.stamp, delta_ns),
            AnyMessage::TFMessage(m) => {
                for t in &mut m.transforms {
                    shift(&mut t.header.stamp, delta_ns);
                }
            }
            AnyMessage::MarkerArray(m) => {
                for marker in &mut m.markers {
                    shift(&mut marker.header.stamp, delta_ns);
                }
            }
        }
        Ok(())
    }
}

/// The QoS to republish a channel with: the node's for its own topics, else from the
/// recorded `offered_qos_profiles`.
pub fn channel_qos(channel: &ChannelInfo) -> QosKind {
    if let Some(t) = channel.node_topic() {
        return t.qos();
    }
    let profiles = channel
        .metadata
        .get("offered_qos_profiles")
        .map(String::as_str)
        .unwrap_or("");
    if profiles.contains("best_effort") {
        if channel.topic == "/clock" {
            QosKind::Clock
        } else {
            QosKind::SensorData
        }
    } else {
        QosKind::Reliable
    }
}

/// Whether a channel is replayed under `topics` (see [`ReplayOptions::topics`]).
pub fn selected(channel: &ChannelInfo, topics: &[String]) -> bool {
    if topics.is_empty() {
        return !matches!(
            channel.node_topic(),
            Some(Topic::WindField | Topic::WindFieldRejected)
        );
    }
    topics.iter().any(|t| {
        *t == channel.topic
            || channel.node_topic().is_some_and(|n| n.name() == t)
            || channel
                .topic
                .strip_suffix(t.as_str())
                .is_some_and(|h| h.ends_with('/'))
    })
}

/// One message ready to go out.
#[derive(Debug, Clone)]
pub struct Scheduled {
    /// Offset from the first selected message, ns of recording time.
    pub offset_ns: u64,
    /// Topic as recorded.
    pub topic: String,
    /// QoS to publish with.
    pub qos: QosKind,
    /// The message, not yet retimed.
    pub message: AnyMessage,
}

/// The selected messages of a recording, decoded, with their offsets; messages that do
/// not decode are skipped and returned as errors.
pub fn schedule(rec: &Recording, topics: &[String]) -> (Vec<Scheduled>, Vec<ReplayError>) {
    let mut out = Vec::new();
    let mut errors = Vec::new();
    let mut first = None;
    for (ch, m) in rec.iter() {
        if !selected(ch, topics) {
            continue;
        }
        let first = *first.get_or_insert(m.log_time_ns);
        match AnyMessage::decode(&ch.schema_name, &m.data) {
            None => errors.push(ReplayError::UnknownSchema {
                topic: ch.topic.clone(),
                schema: ch.schema_name.clone(),
            }),
            Some(Err(source)) => errors.push(ReplayError::Decode {
                topic: ch.topic.clone(),
                log_time_ns: m.log_time_ns,
                source,
            }),
            Some(Ok(message)) => out.push(Scheduled {
                offset_ns: m.log_time_ns - first,
                topic: ch.topic.clone(),
                qos: channel_qos(ch),
                message,
            }),
        }
    }
    // Unknown schemas would be reported once per message; once per topic is enough.
    let mut seen = std::collections::BTreeSet::new();
    errors.retain(|e| match e {
        ReplayError::UnknownSchema { topic, .. } => seen.insert(topic.clone()),
        _ => true,
    });
    (out, errors)
}

/// What a replay did.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct ReplayStats {
    /// Messages published, by topic.
    pub published: BTreeMap<String, u64>,
    /// Publishes that failed.
    pub publish_errors: u64,
    /// The first publish error.
    pub first_publish_error: Option<String>,
    /// RS41 frames decoded for the UDP feeds.
    pub frames_decoded: u64,
    /// Frames the decoder rejected or that carried no position.
    pub frames_undecoded: u64,
    /// UDP sends that failed.
    pub udp_errors: u64,
    /// Rounds played.
    pub rounds: u64,
    /// Latest a message went out after its deadline, ms.
    pub max_lateness_ms: f64,
    /// Shift applied in the first round, ns (0 without `--shift-time now`).
    pub shift_ns: i64,
}

fn now_utc_ns() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64)
}

/// Plays `plan` through `transport` and `feeds` until it ends (or forever with `looped`)
/// or `shutdown` resolves. `first_log_ns` is the recorded log time of the plan's first
/// message (the origin of `--shift-time now`).
pub async fn play(
    plan: &[Scheduled],
    first_log_ns: u64,
    options: &ReplayOptions,
    transport: &mut impl Transport,
    feeds: Option<&GroundStationFeeds>,
    shutdown: impl std::future::Future<Output = ()>,
) -> ReplayStats {
    play_observed(
        plan,
        first_log_ns,
        options,
        transport,
        feeds,
        shutdown,
        |_| {},
    )
    .await
}

/// As [`play`], telling `progress` the recording time (s from the plan's start, growing
/// across rounds) after each message.
pub async fn play_observed(
    plan: &[Scheduled],
    first_log_ns: u64,
    options: &ReplayOptions,
    transport: &mut impl Transport,
    feeds: Option<&GroundStationFeeds>,
    shutdown: impl std::future::Future<Output = ()>,
    mut progress: impl FnMut(f64),
) -> ReplayStats {
    let mut stats = ReplayStats::default();
    tokio::pin!(shutdown);
    let span_ns = plan.last().map_or(0, |s| s.offset_ns);
    let round_ns = span_ns + 1_000_000_000;
    tokio::select! {
        _ = tokio::time::sleep(options.warmup) => {}
        _ = &mut shutdown => return stats,
    }
    let start = tokio::time::Instant::now();
    let base_shift_ns = if options.shift_to_now {
        // Whole milliseconds, so the frames' GPS time moves exactly as the stamps do.
        let d = now_utc_ns() - first_log_ns as i64;
        d - d.rem_euclid(1_000_000)
    } else {
        0
    };
    stats.shift_ns = base_shift_ns;
    let mut decoder = Rs41Decoder::new();
    let mut round: u64 = 0;
    'rounds: loop {
        let round_shift = if options.shift_to_now {
            base_shift_ns + (round * round_ns) as i64
        } else {
            0
        };
        for item in plan {
            let recording_ns = round * round_ns + item.offset_ns;
            if let Speed::Factor(x) = options.speed {
                let due = start + Duration::from_secs_f64(recording_ns as f64 * 1e-9 / x);
                tokio::select! {
                    _ = tokio::time::sleep_until(due) => {}
                    _ = &mut shutdown => break 'rounds,
                }
                let late = tokio::time::Instant::now().saturating_duration_since(due);
                stats.max_lateness_ms = stats.max_lateness_ms.max(late.as_secs_f64() * 1e3);
            }
            let mut message = item.message.clone();
            if round_shift != 0
                && let Err(reason) = message.shift_time(round_shift)
            {
                stats.publish_errors += 1;
                stats
                    .first_publish_error
                    .get_or_insert_with(|| format!("{}: {reason}", item.topic));
            }
            progress(recording_ns as f64 * 1e-9);
            match message.publish(transport, &item.topic, item.qos) {
                Ok(()) => *stats.published.entry(item.topic.clone()).or_default() += 1,
                Err(e) => {
                    stats.publish_errors += 1;
                    if stats.first_publish_error.is_none() {
                        tracing::warn!("replay: publishing on {} failed: {e}", item.topic);
                        stats.first_publish_error = Some(e.to_string());
                    }
                }
            }
            if let (Some(feeds), AnyMessage::Rs41Frame(f)) = (feeds, &message) {
                match decoder.decode(&f.data).ok().and_then(|d| d.json) {
                    Some(json) => {
                        stats.frames_decoded += 1;
                        if feeds.send(&json).is_err() {
                            stats.udp_errors += 1;
                        }
                    }
                    None => stats.frames_undecoded += 1,
                }
            }
            if options.speed == Speed::Max {
                tokio::task::yield_now().await;
            }
        }
        round += 1;
        stats.rounds = round;
        if !options.looped || plan.is_empty() {
            break;
        }
    }
    stats.rounds = stats.rounds.max(round);
    stats
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_parse() {
        assert_eq!("max".parse::<Speed>(), Ok(Speed::Max));
        assert_eq!("10".parse::<Speed>(), Ok(Speed::Factor(10.0)));
        assert!("0".parse::<Speed>().is_err());
        assert!("fast".parse::<Speed>().unwrap_err().contains("fast"));
    }

    #[test]
    fn a_shifted_frame_decodes_to_the_new_gps_time_without_repairs() {
        use crate::downlink::encoder::{Rs41Encoder, SondeTruth};
        use crate::downlink::gps::{Geodetic, GpsTime};
        let site = Geodetic {
            lat_deg: 60.0,
            lon_deg: 25.0,
            alt_m: 20.0,
        };
        let mut enc =
            Rs41Encoder::new(crate::downlink::params::DownlinkParams::default(), site, 1).unwrap();
        let utc_ns = 1_780_313_400_000_000_000;
        let frame = enc
            .encode(&SondeTruth {
                utc_ns,
                position_enu_m: [0.0, 0.0, 100.0],
                velocity_enu_mps: [1.0, 0.0, 5.0],
                temperature_k: 280.0,
                pressure_pa: 95_000.0,
                in_flight: true,
                descending: false,
                xdata: None,
            })
            .unwrap();
        // Across a week boundary and back in time, in whole milliseconds.
        for delta_ms in [3 * WEEK_MS + 1234, -86_400_000 * 3 - 7] {
            let mut bytes = frame.bytes.clone();
            shift_frame_gps_time(&mut bytes, delta_ms).unwrap();
            let d = Rs41Decoder::new().decode(&bytes).unwrap();
            assert_eq!(d.rs_corrected, [0, 0], "parity rewritten");
            assert!(d.crc_failed.is_empty(), "CRCs rewritten");
            let want = GpsTime::from_utc_ns(utc_ns + delta_ms * 1_000_000);
            assert_eq!(d.gps_info.unwrap().time, want);
        }
    }

    #[test]
    fn clock_and_headers_move_by_the_shift() {
        let mut m = AnyMessage::Clock(Clock {
            clock: Time::from_nanos(1_000),
        });
        m.shift_time(2_000_000_000).unwrap();
        assert_eq!(
            m,
            AnyMessage::Clock(Clock {
                clock: Time::from_nanos(2_000_001_000)
            })
        );
        let bytes = m.to_cdr();
        assert!(matches!(
            AnyMessage::decode(Clock::TYPE_NAME, &bytes),
            Some(Ok(AnyMessage::Clock(_)))
        ));
        assert!(AnyMessage::decode("foo_msgs/msg/Bar", &bytes).is_none());
    }
}
