//! The RS41 decoder: Reed–Solomon repair, block CRCs, fields, and the decoder JSON that
//! ground stations read. Stateful per serial, because PTU needs calibration fragments that
//! arrive one per frame.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::calibration::{self, CalibrationState, FRAGMENT_LEN, MeasCounts};
use super::gps::{self, EcefFix, Geodetic, GpsTime};
use super::layout::{self, FrameKind};
use super::reed_solomon::{self, RsError};

/// Why a frame was rejected.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// Neither 320 nor 518 bytes.
    #[error(
        "frame of {len} bytes: expected {} or {}",
        layout::STANDARD_LEN,
        layout::EXTENDED_LEN
    )]
    BadLength { len: usize },
    /// Too many header bits differ from the sync word: not a frame.
    #[error("header has {bit_errors} of 64 bits wrong")]
    BadHeader { bit_errors: u32 },
    /// Reed–Solomon could not repair the frame.
    #[error("Reed–Solomon: {0}")]
    ReedSolomon(#[from] RsError),
    /// The (repaired) frame-type byte does not announce this frame's length.
    #[error("frame type 0x{byte:02X} does not match a {len}-byte frame")]
    FrameType { byte: u8, len: usize },
}

/// Header bit errors above which a frame is rejected.
pub const MAX_HEADER_BIT_ERRORS: u32 = 16;

/// The STATUS block.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Status {
    /// Frame counter.
    pub frame: u16,
    /// Serial.
    pub serial: String,
    /// Battery, 0.1 V.
    pub battery_dv: u8,
    /// The bitfield at 0x0B.
    pub bitfield: u16,
    /// Flags: bit 0 flight mode, bit 1 descent, bit 12 battery low.
    pub flags: u16,
    /// Reference-area temperature, °C.
    pub reference_temperature_c: i8,
    /// Humidity heater PWM.
    pub heater_pwm: u16,
    /// TX power 0..7.
    pub tx_power: u8,
    /// Highest subframe index (0x32).
    pub max_subframe: u8,
    /// This frame's calibration fragment index.
    pub subframe: u8,
    /// This frame's calibration fragment.
    pub fragment: [u8; FRAGMENT_LEN],
}

impl Status {
    /// Parses the 40 data bytes of a STATUS block.
    pub fn parse(d: &[u8]) -> Option<Status> {
        if d.len() < layout::STATUS_LEN {
            return None;
        }
        let mut fragment = [0u8; FRAGMENT_LEN];
        fragment.copy_from_slice(&d[0x18..0x28]);
        Some(Status {
            frame: u16::from_le_bytes([d[0], d[1]]),
            serial: d[2..10].iter().map(|&b| b as char).collect(),
            battery_dv: d[0x0A],
            bitfield: u16::from_le_bytes([d[0x0B], d[0x0C]]),
            flags: u16::from_le_bytes([d[0x0D], d[0x0E]]),
            reference_temperature_c: d[0x10] as i8,
            heater_pwm: u16::from_le_bytes([d[0x13], d[0x14]]),
            tx_power: d[0x15],
            max_subframe: d[0x16],
            subframe: d[0x17],
            fragment,
        })
    }

    /// The 40 data bytes of a STATUS block.
    pub fn to_bytes(&self) -> [u8; layout::STATUS_LEN] {
        let mut d = [0u8; layout::STATUS_LEN];
        d[0..2].copy_from_slice(&self.frame.to_le_bytes());
        for (k, b) in self.serial.bytes().take(8).enumerate() {
            d[2 + k] = b;
        }
        d[0x0A] = self.battery_dv;
        d[0x0B..0x0D].copy_from_slice(&self.bitfield.to_le_bytes());
        d[0x0D..0x0F].copy_from_slice(&self.flags.to_le_bytes());
        d[0x10] = self.reference_temperature_c as u8;
        d[0x13..0x15].copy_from_slice(&self.heater_pwm.to_le_bytes());
        d[0x15] = self.tx_power;
        d[0x16] = self.max_subframe;
        d[0x17] = self.subframe;
        d[0x18..0x28].copy_from_slice(&self.fragment);
        d
    }
}

/// The GPSINFO block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct GpsInfo {
    /// GPS week and time of week.
    pub time: GpsTime,
    /// Twelve (PRN, quality) slots.
    pub slots: [[u8; 2]; 12],
}

impl GpsInfo {
    /// Parses the 30 data bytes of a GPSINFO block.
    pub fn parse(d: &[u8]) -> Option<GpsInfo> {
        if d.len() < layout::GPSINFO_LEN {
            return None;
        }
        let mut slots = [[0u8; 2]; 12];
        for (k, s) in slots.iter_mut().enumerate() {
            *s = [d[6 + 2 * k], d[7 + 2 * k]];
        }
        Some(GpsInfo {
            time: GpsTime {
                week: u16::from_le_bytes([d[0], d[1]]),
                tow_ms: u32::from_le_bytes([d[2], d[3], d[4], d[5]]),
            },
            slots,
        })
    }

    /// The 30 data bytes of a GPSINFO block.
    pub fn to_bytes(&self) -> [u8; layout::GPSINFO_LEN] {
        let mut d = [0u8; layout::GPSINFO_LEN];
        d[0..2].copy_from_slice(&self.time.week.to_le_bytes());
        d[2..6].copy_from_slice(&self.time.tow_ms.to_le_bytes());
        for (k, s) in self.slots.iter().enumerate() {
            d[6 + 2 * k..8 + 2 * k].copy_from_slice(s);
        }
        d
    }
}

/// The GPSPOS block.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GpsPos {
    /// ECEF position and velocity.
    pub fix: EcefFix,
    /// Satellites used.
    pub satellites: u8,
    /// Speed accuracy, 0.1 m/s.
    pub speed_accuracy_dmps: u8,
    /// pDOP × 10.
    pub pdop_x10: u8,
}

impl GpsPos {
    /// Parses the 21 data bytes of a GPSPOS block.
    pub fn parse(d: &[u8]) -> Option<GpsPos> {
        if d.len() < layout::GPSPOS_LEN {
            return None;
        }
        let i32_at = |k: usize| i32::from_le_bytes([d[k], d[k + 1], d[k + 2], d[k + 3]]);
        let i16_at = |k: usize| i16::from_le_bytes([d[k], d[k + 1]]);
        Some(GpsPos {
            fix: EcefFix {
                position_cm: [i32_at(0), i32_at(4), i32_at(8)],
                velocity_cmps: [i16_at(12), i16_at(14), i16_at(16)],
            },
            satellites: d[0x12],
            speed_accuracy_dmps: d[0x13],
            pdop_x10: d[0x14],
        })
    }

    /// The 21 data bytes of a GPSPOS block.
    pub fn to_bytes(&self) -> [u8; layout::GPSPOS_LEN] {
        let mut d = [0u8; layout::GPSPOS_LEN];
        for k in 0..3 {
            d[4 * k..4 * k + 4].copy_from_slice(&self.fix.position_cm[k].to_le_bytes());
            d[12 + 2 * k..14 + 2 * k].copy_from_slice(&self.fix.velocity_cmps[k].to_le_bytes());
        }
        d[0x12] = self.satellites;
        d[0x13] = self.speed_accuracy_dmps;
        d[0x14] = self.pdop_x10;
        d
    }

    /// Geodetic position and east/north/up velocity (m/s) at that position.
    pub fn geodetic(&self) -> (Geodetic, [f64; 3]) {
        let g = gps::ecef_to_geodetic(self.fix.position_cm.map(|c| f64::from(c) / 100.0));
        let v = gps::ecef_to_enu(
            self.fix.velocity_cmps.map(|c| f64::from(c) / 100.0),
            g.lat_deg,
            g.lon_deg,
        );
        (g, v)
    }
}

/// The JSON object a decoder prints per frame, field for field as ground stations read it.
/// Numbers are rounded to the decoders' printed precision.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecoderJson {
    /// Always `RS41`.
    #[serde(rename = "type")]
    pub sonde_type: String,
    /// Frame counter.
    pub frame: u32,
    /// Serial.
    pub id: String,
    /// GPS clock reading, ISO 8601 (see `ref_datetime`).
    pub datetime: String,
    /// Latitude, degrees, 5 decimals.
    pub lat: f64,
    /// Longitude, degrees, 5 decimals.
    pub lon: f64,
    /// Ellipsoidal altitude, m, 5 decimals.
    pub alt: f64,
    /// Horizontal speed, m/s, 5 decimals.
    pub vel_h: f64,
    /// Heading, degrees clockwise from north, 5 decimals.
    pub heading: f64,
    /// Vertical speed, m/s, 5 decimals.
    pub vel_v: f64,
    /// Satellites used.
    pub sats: u8,
    /// Burst-kill countdown, s (65535: none or not yet known).
    pub bt: u16,
    /// Battery, V, 2 decimals.
    pub batt: f64,
    /// Air temperature, °C, 1 decimal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temp: Option<f64>,
    /// Relative humidity, %, 1 decimal.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub humidity: Option<f64>,
    /// Pressure, hPa, 2 decimals.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pressure: Option<f64>,
    /// XDATA text (several blocks joined by `#`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aux: Option<String>,
    /// Variant once known (`RS41-SGP`), else `RS41`.
    pub subtype: String,
    /// Receive frequency, kHz: the sonde's own (calibration fragment 0) once known, else the
    /// frequency the decoder was tuned to ([`Rs41Decoder::with_frequency_khz`]), as the
    /// reference decoder prints it when given one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub freq: Option<u32>,
    /// Mainboard.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rs41_mainboard: Option<String>,
    /// Firmware version.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rs41_mainboard_fw: Option<u32>,
    /// TX frequency, kHz.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tx_frequency: Option<u32>,
    /// Always `GPS`: the datetime is GPS time, not UTC.
    pub ref_datetime: String,
    /// Always `GPS`: the altitude is ellipsoidal.
    pub ref_position: String,
    /// Software version of whoever produced the object (the station requires the key; this
    /// decoder always writes [`DECODER_VERSION`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub version: Option<String>,
    /// Marks simulated frames so the public database checks but never stores them; this
    /// decoder always writes `true`, since what it decodes is usually the twin's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dev: Option<bool>,
}

/// The `version` every decoder JSON object of this decoder carries.
pub const DECODER_VERSION: &str = concat!("sondetwin ", env!("CARGO_PKG_VERSION"));

/// Rounds to `decimals` places, as `printf("%.*f")` would print it.
pub fn round_to(x: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (x * s).round() / s
}

/// Temperature, humidity and pressure as the decoder computed them (unrounded).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Ptu {
    /// °C.
    pub temperature_c: Option<f64>,
    /// %, by the matrix method (what the JSON carries).
    pub humidity_pct: Option<f64>,
    /// %, by the reference decoder's first, empirical method (from the air temperature and
    /// calH alone).
    pub humidity_empirical_pct: Option<f64>,
    /// hPa.
    pub pressure_hpa: Option<f64>,
}

/// Everything decoded from one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodedFrame {
    /// Standard or extended.
    pub kind: FrameKind,
    /// The repaired, descrambled frame.
    pub bytes: Vec<u8>,
    /// Bytes Reed–Solomon corrected in codeword 0 and 1.
    pub rs_corrected: [usize; 2],
    /// Header bits that differed from the sync word.
    pub header_bit_errors: u32,
    /// Ids of blocks whose CRC failed (their content is not used).
    pub crc_failed: Vec<u8>,
    /// STATUS.
    pub status: Option<Status>,
    /// MEAS counts.
    pub meas: Option<MeasCounts>,
    /// GPSINFO.
    pub gps_info: Option<GpsInfo>,
    /// GPSPOS.
    pub gps_pos: Option<GpsPos>,
    /// XDATA texts.
    pub xdata: Vec<String>,
    /// PTU from the calibration known so far.
    pub ptu: Ptu,
    /// The decoder JSON, when the frame has the status and a GPS fix a decoder prints.
    pub json: Option<DecoderJson>,
}

/// The stateful decoder: one calibration state per serial.
#[derive(Debug, Clone, Default)]
pub struct Rs41Decoder {
    calibrations: BTreeMap<String, CalibrationState>,
    tuned_khz: Option<u32>,
}

impl Rs41Decoder {
    /// A decoder that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// A decoder that knows the frequency it listens on, kHz: the JSON's `freq` carries it
    /// until the sonde's own frequency arrives in calibration fragment 0.
    pub fn with_frequency_khz(mut self, khz: u32) -> Self {
        self.tuned_khz = Some(khz);
        self
    }

    /// The calibration known for a serial.
    pub fn calibration(&self, serial: &str) -> Option<&CalibrationState> {
        self.calibrations.get(serial)
    }

    /// Descrambles on-air bytes and decodes them.
    pub fn decode_on_air(&mut self, on_air: &[u8]) -> Result<DecodedFrame, DecodeError> {
        let mut frame = on_air.to_vec();
        super::scramble::xor_mask(&mut frame);
        self.decode(&frame)
    }

    /// Decodes one descrambled frame of 320 or 518 bytes.
    pub fn decode(&mut self, frame: &[u8]) -> Result<DecodedFrame, DecodeError> {
        let kind = match frame.len() {
            layout::STANDARD_LEN => FrameKind::Standard,
            layout::EXTENDED_LEN => FrameKind::Extended,
            len => return Err(DecodeError::BadLength { len }),
        };
        let header_bit_errors: u32 = frame[..8]
            .iter()
            .zip(layout::HEADER)
            .map(|(a, b)| (a ^ b).count_ones())
            .sum();
        if header_bit_errors > MAX_HEADER_BIT_ERRORS {
            return Err(DecodeError::BadHeader {
                bit_errors: header_bit_errors,
            });
        }
        let mut bytes = frame.to_vec();
        bytes[..8].copy_from_slice(&layout::HEADER);
        let rs_corrected = reed_solomon::correct(&mut bytes)?;
        let type_byte = bytes[layout::FRAME_TYPE_AT];
        if type_byte != kind.type_byte() {
            return Err(DecodeError::FrameType {
                byte: type_byte,
                len: frame.len(),
            });
        }

        let mut out = DecodedFrame {
            kind,
            bytes: Vec::new(),
            rs_corrected,
            header_bit_errors,
            crc_failed: Vec::new(),
            status: None,
            meas: None,
            gps_info: None,
            gps_pos: None,
            xdata: Vec::new(),
            ptu: Ptu::default(),
            json: None,
        };
        for block in layout::blocks(&bytes) {
            if !block.crc_ok {
                out.crc_failed.push(block.id);
                continue;
            }
            match block.id {
                layout::ID_STATUS => out.status = Status::parse(block.data),
                layout::ID_MEAS => out.meas = MeasCounts::parse(block.data),
                layout::ID_GPSINFO => out.gps_info = GpsInfo::parse(block.data),
                layout::ID_GPSPOS => out.gps_pos = GpsPos::parse(block.data),
                layout::ID_XDATA if block.data.len() > 1 => out.xdata.push(
                    block.data[1..]
                        .iter()
                        .filter(|b| b.is_ascii_graphic() || **b == b' ')
                        .map(|&b| b as char)
                        .collect(),
                ),
                _ => {}
            }
        }
        out.bytes = bytes;

        let Some(status) = out.status.clone() else {
            return Ok(out);
        };
        let cal = self.calibrations.entry(status.serial.clone()).or_default();
        cal.insert(usize::from(status.subframe), &status.fragment);
        if let Some(m) = &out.meas {
            let pressure_hpa = cal.pressure_hpa(m);
            // Without a pressure sensor the humidity correction takes the pressure of the
            // standard atmosphere at the GPS altitude, or 30 hPa when there is no fix.
            let for_humidity = pressure_hpa
                .or_else(|| {
                    out.gps_pos
                        .map(|p| calibration::standard_pressure_hpa(p.geodetic().0.alt_m))
                })
                .unwrap_or(30.0);
            out.ptu = Ptu {
                temperature_c: cal.temperature_c(m),
                humidity_pct: cal.humidity_pct(m, for_humidity),
                humidity_empirical_pct: cal.humidity_empirical_pct(m),
                pressure_hpa,
            };
        }
        out.json = decoder_json(&status, &out, cal, self.tuned_khz);
        Ok(out)
    }
}

/// The one place decoder JSON is built: `decode`, the live UDP feed and `replay` all take
/// it from here, so every path carries the same keys (the reference decoder's, in its order,
/// plus `version` and `dev`).
fn decoder_json(
    status: &Status,
    f: &DecodedFrame,
    cal: &CalibrationState,
    tuned_khz: Option<u32>,
) -> Option<DecoderJson> {
    let info = f.gps_info?;
    let pos = f.gps_pos?;
    let (g, v) = pos.geodetic();
    if !(-1000.0..=80_000.0).contains(&g.alt_m) {
        return None;
    }
    let (vh, heading, vv) = gps::speed_heading(v);
    Some(DecoderJson {
        sonde_type: "RS41".into(),
        frame: u32::from(status.frame),
        id: status.serial.clone(),
        datetime: info.time.iso(),
        lat: round_to(g.lat_deg, 5),
        lon: round_to(g.lon_deg, 5),
        alt: round_to(g.alt_m, 5),
        vel_h: round_to(vh, 5),
        heading: round_to(heading, 5),
        vel_v: round_to(vv, 5),
        sats: pos.satellites,
        bt: cal.burst_timer().unwrap_or(0xFFFF),
        batt: round_to(f64::from(status.battery_dv) / 10.0, 2),
        temp: f.ptu.temperature_c.map(|t| round_to(t, 1)),
        humidity: f.ptu.humidity_pct.map(|h| round_to(h, 1)),
        pressure: f.ptu.pressure_hpa.map(|p| round_to(p, 2)),
        aux: (!f.xdata.is_empty()).then(|| f.xdata.join("#")),
        subtype: cal.variant().unwrap_or_else(|| "RS41".into()),
        freq: cal.tx_frequency_khz().or(tuned_khz),
        rs41_mainboard: cal.mainboard(),
        rs41_mainboard_fw: cal.firmware(),
        tx_frequency: cal.tx_frequency_khz(),
        ref_datetime: "GPS".into(),
        ref_position: "GPS".into(),
        version: Some(DECODER_VERSION.into()),
        dev: Some(true),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::downlink::encoder::{Rs41Encoder, SondeTruth};
    use crate::downlink::params::DownlinkParams;

    fn frame() -> Vec<u8> {
        let site = Geodetic {
            lat_deg: 50.0,
            lon_deg: 8.0,
            alt_m: 100.0,
        };
        let mut enc = Rs41Encoder::new(DownlinkParams::default(), site, 1).unwrap();
        enc.encode(&SondeTruth {
            utc_ns: 1_780_000_000_000_000_000,
            position_enu_m: [10.0, 20.0, 300.0],
            velocity_enu_mps: [1.0, 2.0, 5.0],
            temperature_k: 285.0,
            pressure_pa: 97_000.0,
            in_flight: true,
            descending: false,
            xdata: None,
        })
        .unwrap()
        .bytes
    }

    #[test]
    fn a_block_with_a_bad_crc_is_reported_and_not_used() {
        let mut f = frame();
        // Change a GPSPOS byte and re-protect the frame, so only the block CRC can tell.
        f[0x114] ^= 0x40;
        reed_solomon::write_parity(&mut f).unwrap();
        let d = Rs41Decoder::new().decode(&f).unwrap();
        assert_eq!(d.rs_corrected, [0, 0]);
        assert_eq!(d.crc_failed, [layout::ID_GPSPOS]);
        assert!(d.gps_pos.is_none() && d.json.is_none());
        assert!(d.status.is_some() && d.gps_info.is_some());
    }

    #[test]
    fn a_frame_type_that_does_not_match_the_length_is_rejected() {
        let mut f = frame();
        f[layout::FRAME_TYPE_AT] = layout::TYPE_EXTENDED;
        reed_solomon::write_parity(&mut f).unwrap();
        assert_eq!(
            Rs41Decoder::new().decode(&f).unwrap_err(),
            DecodeError::FrameType {
                byte: 0xF0,
                len: 320
            }
        );
    }

    #[test]
    fn a_stream_without_the_header_is_not_a_frame() {
        let mut f = frame();
        f[..8].fill(0);
        assert!(matches!(
            Rs41Decoder::new().decode(&f),
            Err(DecodeError::BadHeader { .. })
        ));
    }
}
