//! What a recording holds, in one summary: duration, launch time, topics and counts, burst,
//! peak acceleration, the acceleration-limit exceedances and the landing predictions held
//! against the landing (`sondetwin inspect`).

use serde::Serialize;

use crate::msg::{FlightEvent, FlightState, LandingPrediction, Telemetry};
use crate::node::topics::Topic;
use crate::record::reader::Recording;

/// One topic of the recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TopicCount {
    /// Topic name as recorded.
    pub topic: String,
    /// `pkg/msg/Type`.
    pub schema: String,
    /// Messages recovered.
    pub messages: u64,
}

/// The burst, from the events channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Burst {
    /// Seconds after launch.
    pub t_s: f64,
    /// Altitude of the balloon above the launch point (from the nearest state sample), m.
    pub altitude_m: Option<f64>,
    /// The event's text.
    pub detail: String,
}

/// One acceleration-limit exceedance, from the events channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Exceedance {
    /// Start, s after launch.
    pub start_s: f64,
    /// End, s after launch (none if the recording ends first).
    pub end_s: Option<f64>,
    /// Peak magnitude, m/s² (from the clearing event).
    pub peak_mps2: Option<f64>,
}

/// The peak acceleration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Peak {
    /// Magnitude, m/s².
    pub mps2: f64,
    /// When, s after launch.
    pub t_s: f64,
    /// Where it was read: `telemetry` (a frame's peak), `events` (an exceedance's peak) or
    /// `state` (the radio's acceleration in the ground truth).
    pub source: &'static str,
}

/// What one ground station made of the recorded frames (from the telemetry's `link`).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct StationLoss {
    /// The station's name.
    pub station: String,
    /// Frames heard without a byte error.
    pub clean: u64,
    /// Frames heard with byte errors that Reed–Solomon repaired.
    pub repaired: u64,
    /// Frames heard but too damaged to decode.
    pub undecodable: u64,
    /// Frames sent while the sonde was below the station's radio horizon.
    pub not_in_view: u64,
    /// The last frame the station decoded, s after launch.
    pub last_decoded_s: Option<f64>,
    /// When the station lost the sonde for good: the first frame it missed after its last
    /// decoded one, s after launch (none if it kept it to the end).
    pub lost_at_s: Option<f64>,
    /// The sonde's altitude (GPS, as the frame carries it) at that moment, m.
    pub lost_at_altitude_m: Option<f64>,
    /// Why: `below the horizon` or `too weak` (the reception of that first missed frame).
    pub lost_because: Option<&'static str>,
}

impl StationLoss {
    /// Frames the station did not decode.
    pub fn lost(&self) -> u64 {
        self.undecodable + self.not_in_view
    }
}

/// A landing prediction the node made while flying, held against where the radio landed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictionCheck {
    /// Simulation time of the state its members started from, s.
    pub start_time_s: f64,
    /// Whether the flight had not burst yet then.
    pub burst_ahead: bool,
    /// Members flown, and those that landed.
    pub members: u32,
    pub landed: u32,
    /// The predicted mean landing point, WGS84 and in the launch frame (m east, north).
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub east_m: f64,
    pub north_m: f64,
    /// Semi-axes of its 95 % region, m.
    pub semi_major_95_m: f64,
    pub semi_minor_95_m: f64,
    /// Squared Mahalanobis distance of the recorded landing from the predicted mean (none
    /// without a recorded landing or a spread).
    pub landing_mahalanobis2: Option<f64>,
    /// The 95 % region's bound on it for this many landed members.
    pub k95: f64,
}

impl PredictionCheck {
    fn new(p: &LandingPrediction, landing_m: Option<[f64; 2]>) -> Self {
        let k95 = if p.landed >= 3 {
            crate::predict::prediction_ellipse_k(0.95, p.landed as usize)
        } else {
            f64::NAN
        };
        let m2 = landing_m.map(|[e, n]| {
            crate::predict::mahalanobis2(
                p.landing_sd_east_m,
                p.landing_sd_north_m,
                p.landing_correlation,
                [e - p.landing_east_m, n - p.landing_north_m],
            )
        });
        Self {
            start_time_s: p.start_time_s,
            burst_ahead: p.burst_ahead,
            members: p.members,
            landed: p.landed,
            latitude_deg: p.landing_latitude_deg,
            longitude_deg: p.landing_longitude_deg,
            east_m: p.landing_east_m,
            north_m: p.landing_north_m,
            semi_major_95_m: p.ellipse_95.semi_major_m,
            semi_minor_95_m: p.ellipse_95.semi_minor_m,
            landing_mahalanobis2: m2.filter(|m| m.is_finite()),
            k95,
        }
    }
}

/// The summary of a recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Inspection {
    /// The file.
    pub file: String,
    /// Whether the file was finished (else it was recovered up to `recovery`).
    pub finished: bool,
    /// How reading went.
    pub recovery: String,
    /// Messages recovered.
    pub messages: u64,
    /// From the first to the last message, s of simulation time.
    pub duration_s: f64,
    /// Launch time, ISO 8601 UTC (metadata, else the launch event, else the first message).
    pub launch_time_utc: Option<String>,
    /// Launch time, UTC ns.
    pub launch_utc_ns: Option<i64>,
    /// Seed of the run (metadata).
    pub seed: Option<String>,
    /// Software version that recorded it (metadata).
    pub version: Option<String>,
    /// Every channel with its count.
    pub topics: Vec<TopicCount>,
    /// Event counts by kind name.
    pub events: std::collections::BTreeMap<String, u64>,
    /// The burst, if recorded.
    pub burst: Option<Burst>,
    /// The parachute's opening, if recorded (altitude of the top body).
    pub parachute_open: Option<Burst>,
    /// The landing, if recorded (altitude of the radio).
    pub landing: Option<Burst>,
    /// The line's break, if recorded (altitude of the radio).
    pub line_break: Option<Burst>,
    /// Highest acceleration of the radio (the largest of the sources present).
    pub peak_acceleration: Option<Peak>,
    /// The acceleration limit, m/s², from the exceedance events' text.
    pub acceleration_limit_mps2: Option<f64>,
    /// Exceedances, in order.
    pub exceedances: Vec<Exceedance>,
    /// Telemetry frames that carry the acceleration-limit flag.
    pub flagged_frames: u64,
    /// Each ground station's reception (`link.stations`), in config order.
    pub stations: Vec<StationLoss>,
    /// The landing predictions made while flying, in order, each held against the landing.
    pub predictions: Vec<PredictionCheck>,
}

/// Tallies each station's reception over the telemetry, in time order.
fn station_losses(telemetry: &[(u64, Telemetry)], rel: impl Fn(u64) -> f64) -> Vec<StationLoss> {
    use crate::link::{Outcome, StationTally};
    use crate::msg::StationLink;
    /// One station's tally, and the altitude and cause of the loss its tally dates.
    struct Watch {
        station: String,
        tally: StationTally,
        lost: Option<(f64, &'static str)>,
    }
    let mut stations: Vec<Watch> = Vec::new();
    for (t, tm) in telemetry {
        for l in &tm.link {
            let outcome = match l.reception {
                StationLink::RECEPTION_CLEAN => Outcome::Clean,
                StationLink::RECEPTION_REPAIRED => Outcome::Repaired,
                StationLink::RECEPTION_LOST => Outcome::Undecodable,
                StationLink::RECEPTION_NOT_IN_VIEW => Outcome::NotInView,
                _ => continue,
            };
            let i = match stations.iter().position(|s| s.station == l.station) {
                Some(i) => i,
                None => {
                    stations.push(Watch {
                        station: l.station.clone(),
                        tally: StationTally::default(),
                        lost: None,
                    });
                    stations.len() - 1
                }
            };
            let Watch { tally, lost, .. } = &mut stations[i];
            let was_lost = tally.lost_since_t_s.is_some();
            tally.count(rel(*t), outcome);
            if tally.lost_since_t_s.is_none() {
                *lost = None;
            } else if !was_lost {
                let why = if outcome == Outcome::NotInView {
                    "below the horizon"
                } else {
                    "too weak"
                };
                *lost = Some((tm.altitude_m, why));
            }
        }
    }
    stations
        .into_iter()
        .map(
            |Watch {
                 station,
                 tally: t,
                 lost,
             }| StationLoss {
                station,
                clean: t.clean,
                repaired: t.repaired,
                undecodable: t.undecodable,
                not_in_view: t.not_in_view,
                last_decoded_s: t.last_decoded_t_s,
                lost_at_s: t.lost_since_t_s,
                lost_at_altitude_m: lost.map(|l| l.0),
                lost_because: lost.map(|l| l.1),
            },
        )
        .collect()
}

fn event_name(kind: u8) -> &'static str {
    match kind {
        FlightEvent::LAUNCH => "launch",
        FlightEvent::STRING_DEPLOYED => "string_deployed",
        FlightEvent::ACCEL_LIMIT_EXCEEDED => "accel_limit_exceeded",
        FlightEvent::ACCEL_LIMIT_CLEARED => "accel_limit_cleared",
        FlightEvent::BURST => "burst",
        FlightEvent::PARACHUTE_OPEN => "parachute_open",
        FlightEvent::LANDED => "landed",
        FlightEvent::LINE_BREAK => "line_break",
        FlightEvent::WIND_REJECTED => "wind_rejected",
        FlightEvent::SHUTDOWN => "shutdown",
        _ => "unknown",
    }
}

/// The number after `label` in `text` (`"limit of 30.00 m/s²"` → 30.0).
fn number_after(text: &str, label: &str) -> Option<f64> {
    let rest = &text[text.find(label)? + label.len()..];
    let num: String = rest
        .trim_start()
        .chars()
        .take_while(|c| c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e'))
        .collect();
    num.parse().ok()
}

fn iso_utc(ns: i64) -> String {
    chrono::DateTime::from_timestamp_nanos(ns)
        .format("%Y-%m-%dT%H:%M:%S%.3fZ")
        .to_string()
}

/// Summarises a recording.
pub fn inspect(rec: &Recording) -> Inspection {
    let meta = rec.sondetwin_metadata();
    let get = |k: &str| meta.and_then(|m| m.get(k)).cloned();
    let (events, _) = rec.decoded::<FlightEvent>(Topic::Events);
    let (telemetry, _) = rec.decoded::<Telemetry>(Topic::Telemetry);
    let (states, _) = rec.decoded::<FlightState>(Topic::State);
    let launch_utc_ns = get("launch_utc_ns")
        .and_then(|s| s.trim().parse::<i64>().ok())
        .or_else(|| {
            events
                .iter()
                .find(|(_, e)| e.kind == FlightEvent::LAUNCH)
                .map(|(t, _)| *t as i64)
        })
        .or_else(|| rec.time_range_ns().map(|(a, _)| a as i64));
    let rel = |t_ns: u64| (t_ns as i64 - launch_utc_ns.unwrap_or(0)) as f64 * 1e-9;

    let counts = rec.counts();
    let topics = rec
        .channels
        .values()
        .map(|c| TopicCount {
            topic: c.topic.clone(),
            schema: c.schema_name.clone(),
            messages: counts.get(&c.id).copied().unwrap_or(0),
        })
        .collect();

    let mut event_counts = std::collections::BTreeMap::new();
    let mut exceedances: Vec<Exceedance> = Vec::new();
    let mut limit = None;
    let mut burst = None;
    let (mut parachute_open, mut landing, mut line_break) = (None, None, None);
    let mut landing_m = None;
    let mut peak: Option<Peak> = None;
    let raise = |p: Peak, peak: &mut Option<Peak>| {
        if p.mps2.is_finite() && peak.as_ref().is_none_or(|q| p.mps2 > q.mps2) {
            *peak = Some(p);
        }
    };
    for (t, s) in &states {
        let a = &s.radio_acceleration_mps2;
        raise(
            Peak {
                mps2: (a.x * a.x + a.y * a.y + a.z * a.z).sqrt(),
                t_s: rel(*t),
                source: "state",
            },
            &mut peak,
        );
    }
    let mut flagged_frames = 0;
    for (t, tm) in &telemetry {
        flagged_frames += u64::from(tm.acceleration_limit_exceeded);
        raise(
            Peak {
                mps2: tm.frame_peak_acceleration_mps2,
                t_s: rel(*t),
                source: "telemetry",
            },
            &mut peak,
        );
    }
    for (t, e) in &events {
        *event_counts
            .entry(event_name(e.kind).to_owned())
            .or_insert(0) += 1;
        match e.kind {
            FlightEvent::ACCEL_LIMIT_EXCEEDED => {
                limit = limit.or_else(|| number_after(&e.detail, "limit of"));
                exceedances.push(Exceedance {
                    start_s: rel(*t),
                    end_s: None,
                    peak_mps2: None,
                });
            }
            FlightEvent::ACCEL_LIMIT_CLEARED => {
                let start = number_after(&e.detail, "t =");
                match exceedances.last_mut().filter(|x| x.end_s.is_none()) {
                    Some(x) => {
                        x.end_s = Some(rel(*t));
                        x.peak_mps2 = Some(e.peak_acceleration_mps2);
                    }
                    // The recording started inside an exceedance.
                    None => exceedances.push(Exceedance {
                        start_s: start.unwrap_or(rel(*t)),
                        end_s: Some(rel(*t)),
                        peak_mps2: Some(e.peak_acceleration_mps2),
                    }),
                }
                raise(
                    Peak {
                        mps2: e.peak_acceleration_mps2,
                        t_s: rel(*t),
                        source: "events",
                    },
                    &mut peak,
                );
            }
            FlightEvent::PARACHUTE_OPEN if parachute_open.is_none() => {
                let altitude_m = states
                    .iter()
                    .min_by_key(|(ts, _)| ts.abs_diff(*t))
                    .map(|(_, s)| s.ball_pose.position.z);
                parachute_open = Some(Burst {
                    t_s: rel(*t),
                    altitude_m,
                    detail: e.detail.clone(),
                });
            }
            FlightEvent::LINE_BREAK if line_break.is_none() => {
                let altitude_m = states
                    .iter()
                    .min_by_key(|(ts, _)| ts.abs_diff(*t))
                    .map(|(_, s)| s.radio_pose.position.z);
                line_break = Some(Burst {
                    t_s: rel(*t),
                    altitude_m,
                    detail: e.detail.clone(),
                });
            }
            FlightEvent::LANDED if landing.is_none() => {
                let at = states.iter().min_by_key(|(ts, _)| ts.abs_diff(*t));
                landing_m = at.map(|(_, s)| [s.radio_pose.position.x, s.radio_pose.position.y]);
                let altitude_m = at.map(|(_, s)| s.radio_pose.position.z);
                landing = Some(Burst {
                    t_s: rel(*t),
                    altitude_m,
                    detail: e.detail.clone(),
                });
            }
            FlightEvent::BURST if burst.is_none() => {
                let altitude_m = states
                    .iter()
                    .min_by_key(|(ts, _)| ts.abs_diff(*t))
                    .map(|(_, s)| s.ball_pose.position.z);
                burst = Some(Burst {
                    t_s: rel(*t),
                    altitude_m,
                    detail: e.detail.clone(),
                });
            }
            _ => {}
        }
    }
    Inspection {
        file: rec.path.display().to_string(),
        finished: rec.recovery.finished,
        recovery: rec.recovery.to_string(),
        messages: rec.messages.len() as u64,
        duration_s: rec
            .time_range_ns()
            .map_or(0.0, |(a, b)| (b - a) as f64 * 1e-9),
        launch_time_utc: get("launch_time_utc").or_else(|| launch_utc_ns.map(iso_utc)),
        launch_utc_ns,
        seed: get("seed"),
        version: get("version"),
        topics,
        events: event_counts,
        burst,
        parachute_open,
        landing,
        line_break,
        peak_acceleration: peak,
        acceleration_limit_mps2: limit,
        exceedances,
        flagged_frames,
        stations: station_losses(&telemetry, rel),
        predictions: rec
            .decoded::<LandingPrediction>(Topic::Prediction)
            .0
            .iter()
            .map(|(_, p)| PredictionCheck::new(p, landing_m))
            .collect(),
    }
}

impl std::fmt::Display for Inspection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let opt = |v: &Option<String>| v.clone().unwrap_or_else(|| "unknown".into());
        writeln!(f, "{}", self.file)?;
        writeln!(f, "  {}", self.recovery)?;
        writeln!(f, "  duration      {:.1} s", self.duration_s)?;
        writeln!(f, "  launch time   {}", opt(&self.launch_time_utc))?;
        writeln!(
            f,
            "  seed          {}    version {}",
            opt(&self.seed),
            opt(&self.version)
        )?;
        writeln!(f, "  topics ({} messages)", self.messages)?;
        let width = self.topics.iter().map(|t| t.topic.len()).max().unwrap_or(0);
        for t in &self.topics {
            writeln!(
                f,
                "    {:<width$}  {:>8}  {}",
                t.topic, t.messages, t.schema
            )?;
        }
        if !self.events.is_empty() {
            let list: Vec<String> = self
                .events
                .iter()
                .map(|(k, n)| format!("{k} {n}"))
                .collect();
            writeln!(f, "  events        {}", list.join(", "))?;
        }
        match &self.burst {
            Some(b) => writeln!(
                f,
                "  burst         t = {:.1} s{}: {}",
                b.t_s,
                b.altitude_m
                    .map(|z| format!(", balloon at {z:.0} m"))
                    .unwrap_or_default(),
                b.detail
            )?,
            None => writeln!(f, "  burst         none recorded")?,
        }
        for (name, m, what) in [
            ("line break", &self.line_break, "radio"),
            ("parachute", &self.parachute_open, "top body"),
            ("landing", &self.landing, "radio"),
        ] {
            if let Some(b) = m {
                writeln!(
                    f,
                    "  {name:<13} t = {:.1} s{}: {}",
                    b.t_s,
                    b.altitude_m
                        .map(|z| format!(", {what} at {z:.0} m"))
                        .unwrap_or_default(),
                    b.detail
                )?;
            }
        }
        match &self.peak_acceleration {
            Some(p) => writeln!(
                f,
                "  peak accel    {:.2} m/s² at t = {:.1} s ({})",
                p.mps2, p.t_s, p.source
            )?,
            None => writeln!(f, "  peak accel    none recorded")?,
        }
        let limit = self
            .acceleration_limit_mps2
            .map(|l| format!(" (limit {l:.2} m/s²)"))
            .unwrap_or_default();
        writeln!(
            f,
            "  exceedances   {}{limit}, {} flagged frames",
            self.exceedances.len(),
            self.flagged_frames
        )?;
        for x in &self.exceedances {
            writeln!(
                f,
                "    {:.2} s – {}  peak {}",
                x.start_s,
                x.end_s.map_or("end".into(), |e| format!("{e:.2} s")),
                x.peak_mps2
                    .map_or("unknown".into(), |p| format!("{p:.2} m/s²"))
            )?;
        }
        if !self.predictions.is_empty() {
            writeln!(
                f,
                "  predictions   {} (mean landing, 95 % region; where the radio landed against it)",
                self.predictions.len()
            )?;
        }
        for p in &self.predictions {
            let held = match p.landing_mahalanobis2 {
                Some(m2) => format!(
                    "; landed at Mahalanobis² {m2:.2}, {} (k {:.2})",
                    if m2 <= p.k95 { "inside" } else { "outside" },
                    p.k95
                ),
                None => String::new(),
            };
            writeln!(
                f,
                "    from t = {:.1} s{}: {:.5}°, {:.5}° ({:.0} m E, {:.0} m N), {}/{} landed, {:.0} × {:.0} m{held}",
                p.start_time_s,
                if p.burst_ahead { "" } else { " (after burst)" },
                p.latitude_deg,
                p.longitude_deg,
                p.east_m,
                p.north_m,
                p.landed,
                p.members,
                p.semi_major_95_m,
                p.semi_minor_95_m
            )?;
        }
        for s in &self.stations {
            let lost = match (s.lost_at_s, s.lost_at_altitude_m, s.lost_because) {
                (Some(t), Some(z), Some(why)) => {
                    format!("; lost the sonde at {t:.0} s, {z:.0} m ({why})")
                }
                _ => "; kept the sonde to the end".to_owned(),
            };
            writeln!(
                f,
                "  station {}: {} frames lost of {} ({} below the horizon, {} too weak), {} repaired{lost}",
                s.station,
                s.lost(),
                s.lost() + s.clean + s.repaired,
                s.not_in_view,
                s.undecodable,
                s.repaired
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_read_after_their_label() {
        assert_eq!(
            number_after("acceleration above the limit of 30.00 m/s²", "limit of"),
            Some(30.0)
        );
        assert_eq!(
            number_after("exceedance from t = 12.500 s, peak 4", "t ="),
            Some(12.5)
        );
        assert_eq!(number_after("nothing", "limit of"), None);
    }
}
