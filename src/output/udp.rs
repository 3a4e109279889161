//! UDP feeds on loopback: decoder JSON (one object per datagram, newline-terminated, under
//! 1024 bytes) for a ground station's UDP input mode, and PAYLOAD_SUMMARY JSON for chase maps.
//! Every object carries `"dev": true`, which makes the public database check a frame but never
//! store it, should a ground station forward what the twin sends.

use std::net::{Ipv4Addr, Ipv6Addr, SocketAddr, UdpSocket};

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::downlink::decoder::DecoderJson;
use crate::downlink::params::{ParamsError, UdpOutputs};

/// Largest datagram the ground station takes (it reads into a 1024-byte buffer).
pub const MAX_DATAGRAM_LEN: usize = 1023;
/// The comment every PAYLOAD_SUMMARY carries.
pub const SIMULATION_COMMENT: &str = "sondetwin simulation, not a real sonde";

/// A feed that could not be set up or a datagram that could not be sent.
#[derive(Debug, Error)]
pub enum UdpError {
    /// The destination is not loopback or does not parse.
    #[error(transparent)]
    Address(#[from] ParamsError),
    /// A destination that is not loopback was passed directly.
    #[error("{addr} is not a loopback address")]
    NotLoopback { addr: SocketAddr },
    /// Binding the sending socket failed.
    #[error("binding a UDP socket on {bind}: {source}")]
    Bind {
        bind: SocketAddr,
        source: std::io::Error,
    },
    /// Sending failed.
    #[error("sending {len} bytes to {addr}: {source}")]
    Send {
        addr: SocketAddr,
        len: usize,
        source: std::io::Error,
    },
    /// The object does not fit one datagram even without its optional text.
    #[error("{what} is {len} bytes, more than {MAX_DATAGRAM_LEN}")]
    TooLarge { what: &'static str, len: usize },
}

/// The decoder JSON as the twin sends it: the decoder's object unchanged (it already carries
/// `version` and `dev`), newline-terminated. If it would exceed [`MAX_DATAGRAM_LEN`] the
/// free-text `aux` field is dropped; a datagram is never cut inside the JSON.
pub fn decoder_json_datagram(json: &DecoderJson) -> Result<Vec<u8>, UdpError> {
    let mut j = json.clone();
    let encode = |j: &DecoderJson| {
        let mut bytes = serde_json::to_vec(j).expect("decoder JSON serialises");
        bytes.push(b'\n');
        bytes
    };
    let mut bytes = encode(&j);
    if bytes.len() > MAX_DATAGRAM_LEN && j.aux.is_some() {
        j.aux = None;
        bytes = encode(&j);
    }
    if bytes.len() > MAX_DATAGRAM_LEN {
        return Err(UdpError::TooLarge {
            what: "decoder JSON",
            len: bytes.len(),
        });
    }
    Ok(bytes)
}

/// The PAYLOAD_SUMMARY object chase-map software listens for, with the fields, order and
/// formats the ground station's own summary exporter sends: `model` is the sonde type
/// (`RS41`) and `subtype` the variant, `freq` the receive frequency as `"402.5000 MHz"`,
/// missing PTU values as the station's placeholders (temperature −273, humidity and pressure
/// −1), `heading` −1 while the sonde does not move. Only `comment` differs (it says the
/// sonde is simulated), and `dev` is added.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PayloadSummary {
    /// Always `PAYLOAD_SUMMARY`.
    #[serde(rename = "type")]
    pub kind: String,
    /// Name of the receiving station.
    pub station: String,
    /// The serial.
    pub callsign: String,
    /// Degrees.
    pub latitude: f64,
    /// Degrees.
    pub longitude: f64,
    /// m.
    pub altitude: f64,
    /// Horizontal speed, km/h (the decoder's `vel_h` × 3.6).
    pub speed: f64,
    /// Degrees clockwise from north; −1 while the horizontal speed is zero.
    pub heading: f64,
    /// UTC `HH:MM:SS`.
    pub time: String,
    /// Says the sonde is simulated.
    pub comment: String,
    /// Sonde type, `RS41`.
    pub model: String,
    /// Receive frequency, `402.5000 MHz`.
    pub freq: String,
    /// °C, −273 until the decoder has the temperature calibration.
    pub temp: f64,
    /// Frame counter.
    pub frame: u32,
    /// UTC of the frame, ISO 8601 with offset.
    pub datetime: String,
    /// Burst-kill countdown, s (65535: none).
    pub bt: u16,
    /// %, −1 until known.
    pub humidity: f64,
    /// hPa, −1 until known.
    pub pressure: f64,
    /// Satellites.
    pub sats: u8,
    /// V.
    pub batt: f64,
    /// Signal-to-noise ratio at the station, dB (omitted without a radio link).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snr: Option<f64>,
    /// Variant, e.g. `RS41-SGP` (`RS41` until the calibration names it).
    pub subtype: String,
    /// m/s.
    pub vel_v: f64,
    /// m/s.
    pub vel_h: f64,
    /// XDATA text, when the sonde sends some.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aux: Option<String>,
    /// Always `true`: simulated.
    pub dev: bool,
}

/// What the receiving station adds to a decoded frame's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryContext {
    /// Station name (default `sondetwin`).
    pub station: String,
    /// Receive frequency when the frame does not carry it yet, kHz.
    pub freq_khz: Option<u32>,
    /// Signal-to-noise ratio, dB.
    pub snr_db: Option<f64>,
}

impl Default for SummaryContext {
    fn default() -> Self {
        SummaryContext {
            station: "sondetwin".into(),
            freq_khz: None,
            snr_db: None,
        }
    }
}

/// Unix milliseconds of a decoder datetime `YYYY-MM-DDTHH:MM:SS.sssZ`.
fn unix_ms_of_datetime(datetime: &str) -> Option<i64> {
    let (date, time) = datetime.strip_suffix('Z')?.split_once('T')?;
    let mut d = date.split('-').map(|p| p.parse::<i64>().ok());
    let (y, m, day) = (d.next()??, d.next()??, d.next()??);
    let mut t = time.split(':');
    let (h, min) = (
        t.next()?.parse::<i64>().ok()?,
        t.next()?.parse::<i64>().ok()?,
    );
    let sec: f64 = t.next()?.parse().ok()?;
    // Days from civil (proleptic Gregorian, March-based years).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * (m + if m > 2 { -3 } else { 9 }) + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some(days * 86_400_000 + (h * 3600 + min * 60) * 1000 + (sec * 1000.0).round() as i64)
}

/// UTC of a decoder datetime (GPS clock) as the station's summary writes it: Python's
/// `isoformat()` of an aware datetime, e.g. `2026-12-17T04:25:00.001000+00:00`.
fn utc_iso_of_gps_datetime(datetime: &str) -> Option<String> {
    let ms = unix_ms_of_datetime(datetime)? - crate::downlink::gps::GPS_MINUS_UTC_S * 1000;
    let iso = crate::downlink::gps::iso_from_unix_ms(ms);
    let (whole, frac) = iso.strip_suffix('Z')?.split_once('.')?;
    Some(if frac == "000" {
        format!("{whole}+00:00")
    } else {
        format!("{whole}.{frac}000+00:00")
    })
}

/// `HH:MM:SS` UTC of a decoder datetime (GPS clock, 18 s ahead of UTC).
fn utc_hms_of_gps_datetime(datetime: &str) -> Option<String> {
    let t = datetime.split('T').nth(1)?;
    let mut parts = t.get(..8)?.split(':').map(|p| p.parse::<i64>().ok());
    let (h, m, s) = (parts.next()??, parts.next()??, parts.next()??);
    let utc = (h * 3600 + m * 60 + s - crate::downlink::gps::GPS_MINUS_UTC_S).rem_euclid(86_400);
    Some(format!(
        "{:02}:{:02}:{:02}",
        utc / 3600,
        utc / 60 % 60,
        utc % 60
    ))
}

impl PayloadSummary {
    /// The summary of one decoded frame as `ctx`'s station sends it.
    pub fn from_decoder_json(j: &DecoderJson, ctx: &SummaryContext) -> PayloadSummary {
        let utc_iso = utc_iso_of_gps_datetime(&j.datetime);
        PayloadSummary {
            kind: "PAYLOAD_SUMMARY".into(),
            station: ctx.station.clone(),
            callsign: j.id.clone(),
            latitude: j.lat,
            longitude: j.lon,
            altitude: j.alt,
            speed: j.vel_h * 3.6,
            heading: if j.vel_h > 0.0 { j.heading } else { -1.0 },
            time: utc_hms_of_gps_datetime(&j.datetime).unwrap_or_default(),
            comment: SIMULATION_COMMENT.into(),
            model: j.sonde_type.clone(),
            freq: j
                .freq
                .or(j.tx_frequency)
                .or(ctx.freq_khz)
                .map(|khz| format!("{:.4} MHz", f64::from(khz) / 1000.0))
                .unwrap_or_default(),
            temp: j.temp.unwrap_or(-273.0),
            frame: j.frame,
            datetime: utc_iso.unwrap_or_default(),
            bt: j.bt,
            humidity: j.humidity.unwrap_or(-1.0),
            pressure: j.pressure.unwrap_or(-1.0),
            sats: j.sats,
            batt: j.batt,
            snr: ctx.snr_db.map(|s| crate::downlink::decoder::round_to(s, 1)),
            subtype: j.subtype.clone(),
            vel_v: j.vel_v,
            vel_h: j.vel_h,
            aux: j.aux.clone(),
            dev: true,
        }
    }

    /// The datagram: JSON and a newline.
    pub fn datagram(&self) -> Result<Vec<u8>, UdpError> {
        let mut bytes = serde_json::to_vec(self).expect("summary serialises");
        bytes.push(b'\n');
        if bytes.len() > MAX_DATAGRAM_LEN {
            return Err(UdpError::TooLarge {
                what: "PAYLOAD_SUMMARY",
                len: bytes.len(),
            });
        }
        Ok(bytes)
    }
}

/// A socket that sends to one destination: bound on loopback for a loopback target, on the
/// unspecified address only for a remote target the config allowed.
#[derive(Debug)]
pub struct UdpFeed {
    socket: UdpSocket,
    target: SocketAddr,
}

impl UdpFeed {
    /// A feed to `target`, which must be loopback.
    pub fn new(target: SocketAddr) -> Result<UdpFeed, UdpError> {
        UdpFeed::with_remote(target, false)
    }

    /// A feed to `target`; a target that is not loopback needs `allow_remote`.
    pub fn with_remote(target: SocketAddr, allow_remote: bool) -> Result<UdpFeed, UdpError> {
        let bind: SocketAddr = match (target.ip().is_loopback(), target.is_ipv4()) {
            (true, true) => (Ipv4Addr::LOCALHOST, 0).into(),
            (true, false) => (Ipv6Addr::LOCALHOST, 0).into(),
            (false, _) if !allow_remote => return Err(UdpError::NotLoopback { addr: target }),
            (false, true) => (Ipv4Addr::UNSPECIFIED, 0).into(),
            (false, false) => (Ipv6Addr::UNSPECIFIED, 0).into(),
        };
        let socket = UdpSocket::bind(bind).map_err(|source| UdpError::Bind { bind, source })?;
        Ok(UdpFeed { socket, target })
    }

    /// The destination.
    pub fn target(&self) -> SocketAddr {
        self.target
    }

    /// Sends one datagram. Nobody listening is not an error on UDP; the caller logs and
    /// counts failures rather than stopping.
    pub fn send(&self, datagram: &[u8]) -> Result<(), UdpError> {
        self.socket
            .send_to(datagram, self.target)
            .map(|_| ())
            .map_err(|source| UdpError::Send {
                addr: self.target,
                len: datagram.len(),
                source,
            })
    }
}

/// The two ground-station feeds as the launch config switches them.
#[derive(Debug)]
pub struct GroundStationFeeds {
    decoder_json: Option<UdpFeed>,
    payload_summary: Option<UdpFeed>,
    summary: SummaryContext,
}

impl GroundStationFeeds {
    /// Opens the enabled feeds; warns once for every target that leaves the machine.
    pub fn new(config: &UdpOutputs) -> Result<GroundStationFeeds, UdpError> {
        let remote = config.allow_remote;
        let open = |enabled: bool, key: &'static str, out: &crate::downlink::params::UdpOutput| {
            if !enabled {
                return Ok(None);
            }
            let addr: SocketAddr = out.socket_addr(key, remote)?;
            if !addr.ip().is_loopback() {
                tracing::warn!(
                    "downlink.udp.{key}: sending to {addr}, off this machine \
                     (downlink.udp.allow_remote); objects carry \"dev\": true"
                );
            }
            UdpFeed::with_remote(addr, remote).map(Some)
        };
        Ok(GroundStationFeeds {
            decoder_json: open(
                config.decoder_json.enabled,
                "decoder_json",
                &config.decoder_json,
            )?,
            payload_summary: open(
                config.payload_summary.enabled,
                "payload_summary",
                &config.payload_summary,
            )?,
            summary: SummaryContext {
                station: config.station.clone(),
                ..SummaryContext::default()
            },
        })
    }

    /// The destinations of the enabled feeds (decoder JSON, PAYLOAD_SUMMARY).
    pub fn targets(&self) -> (Option<SocketAddr>, Option<SocketAddr>) {
        (
            self.decoder_json.as_ref().map(UdpFeed::target),
            self.payload_summary.as_ref().map(UdpFeed::target),
        )
    }

    /// The feeds with the station name, frequency and SNR their summaries carry.
    pub fn with_summary_context(mut self, summary: SummaryContext) -> Self {
        self.summary = summary;
        self
    }

    /// Sets the SNR the next summaries carry (from the radio link), dB.
    pub fn set_snr_db(&mut self, snr_db: Option<f64>) {
        self.summary.snr_db = snr_db;
    }

    /// Sends one frame's decoder JSON and its PAYLOAD_SUMMARY to the enabled feeds; returns
    /// the first error after trying both.
    pub fn send(&self, json: &DecoderJson) -> Result<(), UdpError> {
        let a = match &self.decoder_json {
            Some(feed) => decoder_json_datagram(json).and_then(|d| feed.send(&d)),
            None => Ok(()),
        };
        let b = match &self.payload_summary {
            Some(feed) => PayloadSummary::from_decoder_json(json, &self.summary)
                .datagram()
                .and_then(|d| feed.send(&d)),
            None => Ok(()),
        };
        a.and(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gps_datetime_becomes_utc_hms() {
        assert_eq!(
            utc_hms_of_gps_datetime("2015-08-02T11:59:26.000Z").as_deref(),
            Some("11:59:08")
        );
        assert_eq!(
            utc_hms_of_gps_datetime("2015-08-02T00:00:10.000Z").as_deref(),
            Some("23:59:52")
        );
    }

    #[test]
    fn gps_datetime_becomes_the_stations_utc_iso() {
        assert_eq!(
            utc_iso_of_gps_datetime("2015-08-02T11:59:26.000Z").as_deref(),
            Some("2015-08-02T11:59:08+00:00")
        );
        assert_eq!(
            utc_iso_of_gps_datetime("2024-03-01T00:00:10.250Z").as_deref(),
            Some("2024-02-29T23:59:52.250000+00:00")
        );
    }

    #[test]
    fn non_loopback_targets_are_refused() {
        let e = UdpFeed::new("10.0.0.1:50000".parse().unwrap()).unwrap_err();
        assert!(matches!(e, UdpError::NotLoopback { .. }));
    }
}
