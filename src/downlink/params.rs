//! Configuration of the simulated RS41 (the `downlink` section of a launch config).

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::gps::GpsParams;

/// A configuration value that cannot be used; names the key and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ParamsError {
    /// The serial is not 8 printable ASCII characters.
    #[error("downlink.serial = {value:?}: must be 8 printable ASCII characters")]
    SerialNotEightChars { value: String },
    /// The serial is not of the `[C-Z]\d{7}` form ground stations accept.
    #[error(
        "downlink.serial = {value:?}: ground stations only accept a letter C..Z and 7 digits \
         (set downlink.allow_nonstandard_serial to send it anyway)"
    )]
    SerialNotAccepted { value: String },
    /// The frequency is outside the radiosonde band.
    #[error("downlink.tx_frequency_mhz = {value}: must be within 400.0..=406.0")]
    Frequency { value: f64 },
    /// A string does not fit its 10-byte field.
    #[error("downlink.{key} = {value:?}: at most 10 ASCII characters")]
    TooLong { key: &'static str, value: String },
    /// A number out of its range.
    #[error("downlink.{key} = {value}: {rule}")]
    OutOfRange {
        key: &'static str,
        value: f64,
        rule: &'static str,
    },
    /// A UDP address that does not parse.
    #[error("downlink.udp.{key}.address = {value:?}: not an ip:port socket address")]
    Address { key: &'static str, value: String },
    /// A UDP address that is not loopback while remote targets are not allowed.
    #[error(
        "downlink.udp.{key}.address = {value:?}: not a loopback address (set \
         downlink.udp.allow_remote: true to feed a station on another computer)"
    )]
    NotLoopback { key: &'static str, value: String },
    /// The humidity profile is empty or not increasing in altitude.
    #[error("downlink.ptu.humidity_profile: {reason}")]
    HumidityProfile { reason: String },
}

/// Battery model: the voltage sags linearly with time since the first frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BatteryParams {
    /// Voltage at the first frame, V (default `3.0`; sent in steps of 0.1 V).
    pub start_v: f64,
    /// Sag per hour of operation, V/h (default `0.1`).
    pub sag_v_per_h: f64,
    /// Lowest voltage the sag reaches, V (default `2.4`).
    pub min_v: f64,
    /// Voltage below which the battery-low flag (bit 12) is set, V (default `2.5`).
    pub low_v: f64,
    /// Drop per kelvin of the battery below `cold_below_c`, V/K (default `0.004`): cold
    /// cells lose voltage. The battery sits inside the sonde, taken as 20 K above the air.
    pub cold_v_per_k: f64,
    /// Battery temperature below which the cold drop applies, °C (default `0.0`).
    pub cold_below_c: f64,
}

impl Default for BatteryParams {
    fn default() -> Self {
        BatteryParams {
            start_v: 3.0,
            sag_v_per_h: 0.1,
            min_v: 2.4,
            low_v: 2.5,
            cold_v_per_k: 0.004,
            cold_below_c: 0.0,
        }
    }
}

/// The simulated PTU sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PtuParams {
    /// Standard deviation of temperature noise, K (default `0.0`: off).
    pub temperature_sigma_k: f64,
    /// Standard deviation of relative-humidity noise, % (default `0.0`: off).
    pub humidity_sigma_pct: f64,
    /// Standard deviation of pressure noise, Pa (default `0.0`: off).
    pub pressure_sigma_pa: f64,
    /// First-order lag time constant of the temperature sensor, s (default `0.0`: no lag).
    pub temperature_time_constant_s: f64,
    /// First-order lag time constant of the humidity sensor, s (default `0.0`: no lag).
    pub humidity_time_constant_s: f64,
    /// Relative humidity versus altitude above the launch site: `[altitude_m, rh_pct]` points
    /// in increasing altitude, linearly interpolated, held constant beyond the ends (default
    /// `[[0, 75], [1500, 70], [5000, 45], [10000, 20], [15000, 5], [30000, 2]]`).
    pub humidity_profile: Vec<[f64; 2]>,
}

impl Default for PtuParams {
    fn default() -> Self {
        PtuParams {
            temperature_sigma_k: 0.0,
            humidity_sigma_pct: 0.0,
            pressure_sigma_pa: 0.0,
            temperature_time_constant_s: 0.0,
            humidity_time_constant_s: 0.0,
            humidity_profile: vec![
                [0.0, 75.0],
                [1500.0, 70.0],
                [5000.0, 45.0],
                [10_000.0, 20.0],
                [15_000.0, 5.0],
                [30_000.0, 2.0],
            ],
        }
    }
}

/// One UDP feed. Either key may be left out (`--set downlink.udp.decoder_json.address=…`
/// alone is enough): a feed is enabled by default and an empty address is the feed's
/// standard one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UdpOutput {
    /// Whether the feed is sent (default `true`).
    #[serde(default = "enabled_by_default")]
    pub enabled: bool,
    /// Destination `ip:port`: loopback unless [`UdpOutputs::allow_remote`] (default: the
    /// feed's standard address, `127.0.0.1:50000` or `127.0.0.1:55673`).
    #[serde(default)]
    pub address: String,
}

fn enabled_by_default() -> bool {
    true
}

/// The standard destination of a feed by its key.
fn standard_address(key: &str) -> &'static str {
    match key {
        "payload_summary" => "127.0.0.1:55673",
        _ => "127.0.0.1:50000",
    }
}

impl UdpOutput {
    /// The destination, checked to be loopback unless `allow_remote`.
    pub fn socket_addr(
        &self,
        key: &'static str,
        allow_remote: bool,
    ) -> Result<SocketAddr, ParamsError> {
        let address = if self.address.is_empty() {
            standard_address(key)
        } else {
            self.address.as_str()
        };
        let addr: SocketAddr = address.parse().map_err(|_| ParamsError::Address {
            key,
            value: self.address.clone(),
        })?;
        if addr.ip().is_loopback() || allow_remote {
            Ok(addr)
        } else {
            Err(ParamsError::NotLoopback {
                key,
                value: self.address.clone(),
            })
        }
    }
}

/// The ground-station feeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct UdpOutputs {
    /// Decoder JSON, one object per datagram, as a ground station takes in its UDP input mode
    /// (default enabled, `127.0.0.1:50000`).
    #[serde(deserialize_with = "decoder_json_over_default")]
    pub decoder_json: UdpOutput,
    /// PAYLOAD_SUMMARY JSON for chase-map software (default enabled, `127.0.0.1:55673`).
    #[serde(deserialize_with = "payload_summary_over_default")]
    pub payload_summary: UdpOutput,
    /// Let the feeds go to addresses that are not loopback, e.g. a ground station on another
    /// computer of the local network (default `false`: loopback only). The node warns at
    /// start for every remote target; every object still carries `"dev": true`.
    pub allow_remote: bool,
    /// Station name the PAYLOAD_SUMMARY carries (default `sondetwin`).
    pub station: String,
}

/// The Airspy SpyServer (`crate::output::spyserver`): live IQ and spectrum of the band around
/// the sonde for a ground station's radio chain, on 127.0.0.1 only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpyServerParams {
    /// Serve it (default `false`; `run --spyserver` switches it on).
    pub enabled: bool,
    /// TCP port on 127.0.0.1 (default `5555`, the clients' default; 0: any free port, logged).
    pub port: u16,
}

impl Default for SpyServerParams {
    fn default() -> Self {
        SpyServerParams {
            enabled: false,
            port: 5555,
        }
    }
}

/// A [`UdpOutput`] as written in a config: each key may be left out and keeps the feed's own
/// default (the two feeds differ in their default address, so a struct-level default cannot
/// give it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct UdpOutputKeys {
    enabled: Option<bool>,
    address: Option<String>,
}

impl UdpOutputKeys {
    fn over(self, default: UdpOutput) -> UdpOutput {
        UdpOutput {
            enabled: self.enabled.unwrap_or(default.enabled),
            address: self.address.unwrap_or(default.address),
        }
    }
}

fn decoder_json_over_default<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<UdpOutput, D::Error> {
    Ok(UdpOutputKeys::deserialize(d)?.over(UdpOutputs::default().decoder_json))
}

fn payload_summary_over_default<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<UdpOutput, D::Error> {
    Ok(UdpOutputKeys::deserialize(d)?.over(UdpOutputs::default().payload_summary))
}

impl Default for UdpOutputs {
    fn default() -> Self {
        UdpOutputs {
            decoder_json: UdpOutput {
                enabled: true,
                address: "127.0.0.1:50000".into(),
            },
            payload_summary: UdpOutput {
                enabled: true,
                address: "127.0.0.1:55673".into(),
            },
            allow_remote: false,
            station: "sondetwin".into(),
        }
    }
}

/// What clock the frames' GPS time follows when a run is paced faster than real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrameTime {
    /// Launch time plus simulation time (the default): one GPS second per frame, so rates
    /// from time stamps (climb from altitude, acceleration from velocity) are physical; at
    /// speed N the frames run ahead of the wall clock by t·(1 − 1/N), past a station's 3 h
    /// window after 3 h·N/(N − 1) of flight.
    #[default]
    Simulation,
    /// Launch time plus simulation time divided by the speed: each frame carries the wall
    /// clock at which the node sends it, so station clock checks and "newer than the last"
    /// ordering hold at any speed; rates computed from time stamps come out N times too
    /// high (the frame counter and the velocities in the frame stay physical). Runs at
    /// `speed: max` keep simulation time (there is no wall clock to follow).
    WallClock,
}

/// Configuration of the simulated RS41.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DownlinkParams {
    /// Serial, 8 characters (must match `[C-Z]\d{7}` unless `allow_nonstandard_serial`), or
    /// `auto` (the default): a fresh serial per run, `T` and 7 digits derived from the run's
    /// seed and launch second ([`resolve_serial`]), so a run with a pinned `launch.time`
    /// repeats its serial and a `launch.time: now` run gets a new one (chase maps ignore a
    /// sonde whose summaries are not newer than the last of the same callsign).
    pub serial: String,
    /// Send a serial that ground stations reject (default `false`).
    pub allow_nonstandard_serial: bool,
    /// Transmit frequency, MHz, 400..406 (default `402.5`; sent in steps of 10/64 kHz).
    pub tx_frequency_mhz: f64,
    /// Firmware version written to the calibration array (default `20214`).
    pub firmware: u16,
    /// Variant string (default `"RS41-SGP"`: the 8th character `P` announces pressure).
    pub variant: String,
    /// Mainboard string (default `"RSM421"`).
    pub mainboard: String,
    /// Counter of the first frame (default `0`, so calibration fragment 0 comes first).
    pub first_frame: u16,
    /// TX power setting 0..7 (default `7`).
    pub tx_power: u8,
    /// Battery model.
    pub battery: BatteryParams,
    /// Send 518-byte extended frames (default `false`: standard 320-byte frames).
    pub extended_frames: bool,
    /// Put the caller's XDATA text into extended frames (default `false`, so standard
    /// decoders see a standard sonde).
    pub xdata: bool,
    /// Burst-kill timer, s (default `30600`, 8.5 h): the countdown the sonde sends in
    /// calibration fragment 0x32, from launch on (`0xFFFF` before launch and with `none`).
    pub burst_kill_timer_s: Option<u16>,
    /// GPS receiver model.
    pub gps: GpsParams,
    /// PTU sensor model.
    pub ptu: PtuParams,
    /// Seed of the sensor noise (default none: the encoder's caller passes the launch
    /// config's seed).
    pub seed: Option<u64>,
    /// Ground-station feeds.
    pub udp: UdpOutputs,
    /// The SpyServer for a station's radio chain (default off).
    pub spyserver: SpyServerParams,
    /// How long the sonde goes on transmitting after it has landed, s (default `300.0`; the
    /// flight ends then).
    pub after_landing_s: f64,
    /// Clock of the frames' GPS time in accelerated runs (default `simulation`).
    pub frame_time: FrameTime,
}

impl Default for DownlinkParams {
    fn default() -> Self {
        DownlinkParams {
            serial: AUTO_SERIAL.into(),
            allow_nonstandard_serial: false,
            tx_frequency_mhz: 402.5,
            firmware: 20214,
            variant: "RS41-SGP".into(),
            mainboard: "RSM421".into(),
            first_frame: 0,
            tx_power: 7,
            battery: BatteryParams::default(),
            extended_frames: false,
            xdata: false,
            burst_kill_timer_s: Some(30_600),
            gps: GpsParams::default(),
            ptu: PtuParams::default(),
            seed: None,
            udp: UdpOutputs::default(),
            spyserver: SpyServerParams::default(),
            after_landing_s: 300.0,
            frame_time: FrameTime::default(),
        }
    }
}

/// The `downlink.serial` value that asks for a fresh serial per run.
pub const AUTO_SERIAL: &str = "auto";

/// The serial a run sends: `serial` itself unless it is [`AUTO_SERIAL`], else `T` and seven
/// digits from a hash (SplitMix64) of the seed and the launch second. Pure: the same seed and
/// launch time give the same serial.
pub fn resolve_serial(serial: &str, seed: u64, launch_utc_ns: i64) -> String {
    if serial != AUTO_SERIAL {
        return serial.to_owned();
    }
    let mix = |mut z: u64| {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let launch_s = launch_utc_ns.div_euclid(1_000_000_000) as u64;
    format!("T{:07}", mix(mix(seed) ^ launch_s) % 10_000_000)
}

/// Whether a serial is of the form ground stations and the public database accept.
pub fn serial_is_standard(serial: &str) -> bool {
    let b = serial.as_bytes();
    b.len() == 8 && (b'C'..=b'Z').contains(&b[0]) && b[1..].iter().all(u8::is_ascii_digit)
}

impl DownlinkParams {
    /// Checks every value; the error names the key and the value.
    pub fn validate(&self) -> Result<(), ParamsError> {
        // `auto` is resolved per run, always to a standard serial.
        let s = &self.serial;
        if s != AUTO_SERIAL {
            if s.len() != 8 || !s.bytes().all(|b| b.is_ascii_graphic()) {
                return Err(ParamsError::SerialNotEightChars { value: s.clone() });
            }
            if !self.allow_nonstandard_serial && !serial_is_standard(s) {
                return Err(ParamsError::SerialNotAccepted { value: s.clone() });
            }
        }
        if !(400.0..=406.0).contains(&self.tx_frequency_mhz) {
            return Err(ParamsError::Frequency {
                value: self.tx_frequency_mhz,
            });
        }
        for (key, value) in [("variant", &self.variant), ("mainboard", &self.mainboard)] {
            if value.len() > 10 || !value.is_ascii() {
                return Err(ParamsError::TooLong {
                    key,
                    value: value.clone(),
                });
            }
        }
        let range = |key: &'static str, value: f64, ok: bool, rule: &'static str| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ParamsError::OutOfRange { key, value, rule })
            }
        };
        let b = &self.battery;
        range(
            "battery.start_v",
            b.start_v,
            (0.0..=25.5).contains(&b.start_v),
            "must be in 0..=25.5",
        )?;
        range(
            "battery.sag_v_per_h",
            b.sag_v_per_h,
            b.sag_v_per_h >= 0.0,
            "must be >= 0",
        )?;
        range(
            "battery.min_v",
            b.min_v,
            (0.0..=b.start_v).contains(&b.min_v),
            "must be in 0..=start_v",
        )?;
        range("battery.low_v", b.low_v, b.low_v >= 0.0, "must be >= 0")?;
        range(
            "battery.cold_v_per_k",
            b.cold_v_per_k,
            b.cold_v_per_k >= 0.0,
            "must be >= 0",
        )?;
        range(
            "battery.cold_below_c",
            b.cold_below_c,
            true,
            "must be finite",
        )?;
        range(
            "tx_power",
            f64::from(self.tx_power),
            self.tx_power <= 7,
            "must be in 0..=7",
        )?;
        let g = &self.gps;
        range(
            "gps.satellites",
            f64::from(g.satellites),
            g.satellites <= 12,
            "must be in 0..=12",
        )?;
        range(
            "gps.pdop",
            g.pdop,
            (0.0..=25.5).contains(&g.pdop),
            "must be in 0..=25.5",
        )?;
        range(
            "gps.speed_accuracy_mps",
            g.speed_accuracy_mps,
            (0.0..=25.5).contains(&g.speed_accuracy_mps),
            "must be in 0..=25.5",
        )?;
        for (key, v) in [
            ("gps.horizontal_sigma_m", g.horizontal_sigma_m),
            ("gps.vertical_sigma_m", g.vertical_sigma_m),
            ("gps.velocity_sigma_mps", g.velocity_sigma_mps),
            ("ptu.temperature_sigma_k", self.ptu.temperature_sigma_k),
            ("ptu.humidity_sigma_pct", self.ptu.humidity_sigma_pct),
            ("ptu.pressure_sigma_pa", self.ptu.pressure_sigma_pa),
            (
                "ptu.temperature_time_constant_s",
                self.ptu.temperature_time_constant_s,
            ),
            (
                "ptu.humidity_time_constant_s",
                self.ptu.humidity_time_constant_s,
            ),
        ] {
            range(key, v, v >= 0.0, "must be >= 0")?;
        }
        let prof = &self.ptu.humidity_profile;
        if prof.is_empty() {
            return Err(ParamsError::HumidityProfile {
                reason: "needs at least one [altitude_m, rh_pct] point".into(),
            });
        }
        for w in prof.windows(2) {
            if w[1][0].partial_cmp(&w[0][0]) != Some(std::cmp::Ordering::Greater) {
                return Err(ParamsError::HumidityProfile {
                    reason: format!("altitudes must increase ({} then {})", w[0][0], w[1][0]),
                });
            }
        }
        if let Some(p) = prof.iter().find(|p| !(0.0..=100.0).contains(&p[1])) {
            return Err(ParamsError::HumidityProfile {
                reason: format!("rh_pct {} at {} m outside 0..=100", p[1], p[0]),
            });
        }
        let remote = self.udp.allow_remote;
        self.udp.decoder_json.socket_addr("decoder_json", remote)?;
        self.udp
            .payload_summary
            .socket_addr("payload_summary", remote)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_parse_from_an_empty_map() {
        DownlinkParams::default().validate().unwrap();
        let p: DownlinkParams = serde_json::from_str("{}").unwrap();
        assert_eq!(p, DownlinkParams::default());
    }

    #[test]
    fn unknown_keys_are_rejected() {
        assert!(serde_json::from_str::<DownlinkParams>(r#"{"serail": "S1234567"}"#).is_err());
    }

    #[test]
    fn serials_ground_stations_reject_are_refused_unless_allowed() {
        for bad in ["A1234567", "S123456", "S12345678", "s1234567", "S12E4567"] {
            let mut p = DownlinkParams {
                serial: bad.into(),
                ..DownlinkParams::default()
            };
            assert!(p.validate().is_err(), "{bad}");
            p.allow_nonstandard_serial = true;
            assert_eq!(p.validate().is_ok(), bad.len() == 8, "{bad}");
        }
        assert!(serial_is_standard("Z9999999") && serial_is_standard("C0000000"));
    }

    #[test]
    fn udp_destinations_must_be_loopback() {
        let mut p = DownlinkParams::default();
        p.udp.payload_summary.address = "192.168.1.5:55673".into();
        let e = p.validate().unwrap_err();
        assert!(
            e.to_string().contains("payload_summary") && e.to_string().contains("allow_remote"),
            "{e}"
        );
        p.udp.allow_remote = true;
        p.validate().unwrap();
        p.udp.decoder_json.address = "not-an-address".into();
        assert!(matches!(p.validate(), Err(ParamsError::Address { .. })));
    }

    #[test]
    fn auto_serials_are_standard_fresh_per_launch_second_and_repeatable() {
        let launch = 1_800_000_000_000_000_000;
        let a = resolve_serial(AUTO_SERIAL, 1, launch);
        assert!(serial_is_standard(&a), "{a}");
        assert_eq!(a, resolve_serial(AUTO_SERIAL, 1, launch + 999_999_999));
        assert_ne!(a, resolve_serial(AUTO_SERIAL, 1, launch + 1_000_000_000));
        assert_ne!(a, resolve_serial(AUTO_SERIAL, 2, launch));
        assert_eq!(resolve_serial("S1234567", 1, launch), "S1234567");
    }

    #[test]
    fn frequency_outside_the_band_is_named() {
        let p = DownlinkParams {
            tx_frequency_mhz: 433.0,
            ..DownlinkParams::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("tx_frequency_mhz = 433")
        );
    }
}
