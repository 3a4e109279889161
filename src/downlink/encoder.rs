//! The RS41 frame encoder: one simulated second of sonde truth in, one frame (and the
//! telemetry it carries) out. Pure: the caller supplies time, state and the seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use thiserror::Error;

use super::calibration::{
    self, CalibrationArray, CalibrationState, FRAGMENTS, MeasCounts, SondeIdentity,
};
use super::decoder::{GpsInfo, GpsPos, Status};
use super::gps::{self, Geodetic, GpsTime};
use super::layout::{self, FrameKind};
use super::params::{DownlinkParams, ParamsError};
use super::ptu::PtuSensor;
use super::{reed_solomon, scramble};

/// The sonde's true state at the instant a frame is stamped, from the flight model and the
/// atmosphere model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SondeTruth {
    /// UTC, nanoseconds since the Unix epoch.
    pub utc_ns: i64,
    /// Position east, north, up of the launch site, m (up = height above the site).
    pub position_enu_m: [f64; 3],
    /// Velocity east, north, up, m/s.
    pub velocity_enu_mps: [f64; 3],
    /// Ambient air temperature, K.
    pub temperature_k: f64,
    /// Ambient air pressure, Pa.
    pub pressure_pa: f64,
    /// The sonde is flying (sets the flight-mode flag).
    pub in_flight: bool,
    /// The sonde is descending after burst (sets the descent flag).
    pub descending: bool,
    /// Text for an XDATA block (sent only with `extended_frames` and `xdata` on), printable
    /// ASCII, at most [`MAX_XDATA_LEN`] characters.
    pub xdata: Option<String>,
}

/// The longest XDATA text an extended frame holds.
pub const MAX_XDATA_LEN: usize = layout::EXTENDED_LEN - layout::TAIL_AT - 5 - 4;

/// The per-frame telemetry the sonde transmits, as a decoder holding the full calibration
/// reads it back from the frame (so quantisation and sensor noise are included).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Telemetry {
    /// Frame counter.
    pub frame: u16,
    /// Serial.
    pub serial: String,
    /// UTC the frame was stamped with, ns since the Unix epoch.
    pub utc_ns: i64,
    /// GPS week and time of week in the frame.
    pub gps_time: GpsTime,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Ellipsoidal altitude, m.
    pub alt_m: f64,
    /// Velocity east, m/s.
    pub vel_east_mps: f64,
    /// Velocity north, m/s.
    pub vel_north_mps: f64,
    /// Velocity up, m/s.
    pub vel_up_mps: f64,
    /// Air temperature, °C.
    pub temperature_c: f64,
    /// Relative humidity, %.
    pub humidity_pct: f64,
    /// Pressure, Pa (none for variants without a pressure sensor).
    pub pressure_pa: Option<f64>,
    /// Battery, V.
    pub battery_v: f64,
    /// Satellites used.
    pub satellites: u8,
    /// Flight-mode flag.
    pub in_flight: bool,
    /// Descent flag.
    pub descending: bool,
    /// Peak acceleration magnitude over the frame's second, m/s² (set by the caller from the
    /// acceleration-flag module).
    pub peak_accel_mps2: Option<f64>,
    /// Whether the acceleration limit was exceeded in the frame's second (set by the caller).
    pub accel_limit_exceeded: Option<bool>,
}

/// One encoded frame.
#[derive(Debug, Clone, PartialEq)]
pub struct EncodedFrame {
    /// The descrambled frame (320 or 518 bytes), parity and CRCs in place.
    pub bytes: Vec<u8>,
    /// What it carries.
    pub telemetry: Telemetry,
}

impl EncodedFrame {
    /// The bytes as transmitted (scrambled).
    pub fn on_air(&self) -> Vec<u8> {
        scramble::scrambled(&self.bytes)
    }
}

/// Why a frame could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum EncodeError {
    /// A truth value is NaN or infinite.
    #[error("{quantity} is not finite at utc_ns {utc_ns}")]
    NonFinite { quantity: &'static str, utc_ns: i64 },
    /// The XDATA text is too long or not printable ASCII.
    #[error("XDATA text of {len} bytes: at most {MAX_XDATA_LEN} printable ASCII characters")]
    Xdata { len: usize },
}

/// The simulated sonde: configuration, calibration, frame counter, sensor state and RNG.
#[derive(Debug, Clone)]
pub struct Rs41Encoder {
    params: DownlinkParams,
    site: Geodetic,
    calibration: CalibrationArray,
    full_calibration: CalibrationState,
    counter: u16,
    first_utc_ns: Option<i64>,
    ptu: PtuSensor,
    rng: ChaCha8Rng,
}

impl Rs41Encoder {
    /// A sonde at `site` (WGS84, ellipsoidal altitude) whose noise is seeded by
    /// `params.seed`, or by `launch_seed` when that is unset. A serial still `auto` here is
    /// resolved from the seed alone (the twin resolves it with the launch time first).
    pub fn new(
        mut params: DownlinkParams,
        site: Geodetic,
        launch_seed: u64,
    ) -> Result<Self, ParamsError> {
        params.validate()?;
        params.serial = super::params::resolve_serial(&params.serial, launch_seed, 0);
        let calibration = CalibrationArray::simulator(&SondeIdentity {
            serial: params.serial.clone(),
            tx_frequency_mhz: params.tx_frequency_mhz,
            firmware: params.firmware,
            variant: params.variant.clone(),
            mainboard: params.mainboard.clone(),
        });
        let mut full_calibration = CalibrationState::default();
        for i in 0..FRAGMENTS {
            full_calibration.insert(i, &calibration.fragment(i));
        }
        // A fixed tweak keeps the downlink's stream apart from other users of the launch seed.
        let seed = params.seed.unwrap_or(launch_seed ^ 0x5253_3431_0000_0000);
        Ok(Rs41Encoder {
            counter: params.first_frame,
            ptu: PtuSensor::new(params.ptu.clone()),
            site,
            calibration,
            full_calibration,
            first_utc_ns: None,
            rng: ChaCha8Rng::seed_from_u64(seed),
            params,
        })
    }

    /// Calibration fragment `index` as sent now: fragment 0x32 carries the burst-kill
    /// countdown (outside the array's CRC), counting down from launch.
    fn fragment(&self, index: usize, in_flight: bool, elapsed_s: f64) -> [u8; 16] {
        let mut f = self.calibration.fragment(index);
        if index == calibration::offset::BURST_TIMER / calibration::FRAGMENT_LEN {
            let countdown = match self.params.burst_kill_timer_s {
                Some(total) if in_flight => (f64::from(total) - elapsed_s).max(0.0) as u16,
                _ => 0xFFFF,
            };
            f[..2].copy_from_slice(&countdown.to_le_bytes());
        }
        f
    }

    /// The serial the sonde sends (`auto` resolved).
    pub fn serial(&self) -> &str {
        &self.params.serial
    }

    /// The configuration.
    pub fn params(&self) -> &DownlinkParams {
        &self.params
    }

    /// The calibration array the sonde cycles through.
    pub fn calibration(&self) -> &CalibrationArray {
        &self.calibration
    }

    /// The counter the next frame will carry.
    pub fn next_frame(&self) -> u16 {
        self.counter
    }

    /// Makes the next frame from the truth at its instant and advances the counter.
    pub fn encode(&mut self, truth: &SondeTruth) -> Result<EncodedFrame, EncodeError> {
        let utc_ns = truth.utc_ns;
        let finite = [
            (
                "position_enu_m",
                truth.position_enu_m.iter().all(|v| v.is_finite()),
            ),
            (
                "velocity_enu_mps",
                truth.velocity_enu_mps.iter().all(|v| v.is_finite()),
            ),
            ("temperature_k", truth.temperature_k.is_finite()),
            ("pressure_pa", truth.pressure_pa.is_finite()),
        ];
        if let Some((quantity, _)) = finite.iter().find(|(_, ok)| !ok) {
            return Err(EncodeError::NonFinite { quantity, utc_ns });
        }
        let xdata = match (
            &truth.xdata,
            self.params.extended_frames && self.params.xdata,
        ) {
            (Some(text), true) => {
                if text.len() > MAX_XDATA_LEN || !text.bytes().all(|b| (0x20..0x7F).contains(&b)) {
                    return Err(EncodeError::Xdata { len: text.len() });
                }
                Some(text.as_str())
            }
            _ => None,
        };

        let first = *self.first_utc_ns.get_or_insert(utc_ns);
        let elapsed_s = (utc_ns - first) as f64 * 1e-9;
        let b = &self.params.battery;
        let battery_c = truth.temperature_k - 273.15 + 20.0;
        let cold = b.cold_v_per_k * (b.cold_below_c - battery_c).max(0.0);
        let battery_v = (b.start_v - b.sag_v_per_h * elapsed_s / 3600.0 - cold).max(b.min_v);
        let battery_dv = (battery_v * 10.0).round().clamp(0.0, 255.0) as u8;

        let truth_geo = gps::local_to_geodetic(self.site, truth.position_enu_m);
        let fix = gps::measure_fix(
            &self.params.gps,
            truth_geo,
            truth.velocity_enu_mps,
            &mut self.rng,
        );
        let reading = self.ptu.read(
            elapsed_s,
            truth.temperature_k,
            truth.pressure_pa,
            truth.position_enu_m[2],
            &mut self.rng,
        );
        // The reference-area (board) temperature inside the sonde's box.
        let board_c = reading.temperature_c + 20.0;
        let subframe = usize::from(self.counter) % FRAGMENTS;
        let mut flags = 0u16;
        if truth.in_flight {
            flags |= 1;
        }
        if truth.descending {
            flags |= 1 << 1;
        }
        if battery_v < b.low_v {
            flags |= 1 << 12;
        }
        let status = Status {
            frame: self.counter,
            serial: self.params.serial.clone(),
            battery_dv,
            bitfield: 0,
            flags,
            reference_temperature_c: board_c.round().clamp(-128.0, 127.0) as i8,
            heater_pwm: 0,
            tx_power: self.params.tx_power,
            max_subframe: (FRAGMENTS - 1) as u8,
            subframe: subframe as u8,
            fragment: self.fragment(subframe, truth.in_flight, elapsed_s),
        };
        let g = &self.params.gps;
        let gps_time = GpsTime::from_utc_ns(utc_ns);
        let (used, pdop) = g.constellation(elapsed_s);
        let mut slots = [[0u8; 2]; 12];
        for (k, s) in slots.iter_mut().take(usize::from(g.satellites)).enumerate() {
            // Tracked satellites beyond the ones used show a weaker quality.
            let quality = if k < usize::from(used) { 0x5E } else { 0x27 };
            *s = [(2 * k + 1) as u8, quality];
        }
        let gps_pos = GpsPos {
            fix,
            satellites: used,
            speed_accuracy_dmps: (g.speed_accuracy_mps * 10.0).round().clamp(0.0, 255.0) as u8,
            pdop_x10: (pdop * 10.0).round().clamp(0.0, 255.0) as u8,
        };

        let has_pressure = self.full_calibration.has_pressure_sensor();
        let sensor_centi_c = (board_c * 100.0).round().clamp(-32768.0, 32767.0) as i16;
        let mut meas = MeasCounts {
            temperature: calibration::encode_temperature(reading.temperature_c),
            humidity: [0; 3],
            humidity_temperature: calibration::encode_humidity_temperature(
                reading.temperature_c + calibration::SIM_HUMIDITY_SENSOR_HEATING_C,
            ),
            pressure: if has_pressure {
                calibration::encode_pressure(reading.pressure_hpa, 0.01 * f64::from(sensor_centi_c))
            } else {
                [0; 3]
            },
            word_24: 0,
            pressure_sensor_temperature_centi_c: if has_pressure { sensor_centi_c } else { 0 },
            word_28: 0,
        };
        // The humidity counts are those the decoder's matrix method turns into the reading,
        // from the temperatures and the pressure it will have: the decoded one, or without a
        // sensor the standard atmosphere's at the GPS altitude the frame carries.
        let cal = &self.full_calibration;
        let pressure_for_humidity = cal
            .pressure_hpa(&meas)
            .unwrap_or_else(|| calibration::standard_pressure_hpa(gps_pos.geodetic().0.alt_m));
        meas.humidity = calibration::encode_humidity(
            reading.humidity_pct,
            cal.temperature_c(&meas).unwrap_or(reading.temperature_c),
            cal.humidity_sensor_temperature_c(&meas)
                .unwrap_or(reading.temperature_c),
            pressure_for_humidity,
        );

        let kind = if self.params.extended_frames {
            FrameKind::Extended
        } else {
            FrameKind::Standard
        };
        let mut frame = Vec::with_capacity(kind.frame_len());
        frame.extend_from_slice(&layout::HEADER);
        frame.resize(reed_solomon::MESSAGE_START, 0);
        frame.push(kind.type_byte());
        layout::push_block(&mut frame, layout::ID_STATUS, &status.to_bytes());
        layout::push_block(&mut frame, layout::ID_MEAS, &meas.to_bytes());
        layout::push_block(
            &mut frame,
            layout::ID_GPSINFO,
            &GpsInfo {
                time: gps_time,
                slots,
            }
            .to_bytes(),
        );
        layout::push_block(&mut frame, layout::ID_GPSRAW, &[0u8; layout::GPSRAW_LEN]);
        layout::push_block(&mut frame, layout::ID_GPSPOS, &gps_pos.to_bytes());
        debug_assert_eq!(frame.len(), layout::TAIL_AT);
        if let Some(text) = xdata {
            // The first XDATA byte is the instrument's place in the daisy chain.
            let mut data = vec![0x01];
            data.extend_from_slice(text.as_bytes());
            layout::push_block(&mut frame, layout::ID_XDATA, &data);
        }
        let empty_len = kind.frame_len() - frame.len() - 4;
        layout::push_block(&mut frame, layout::ID_EMPTY, &vec![0u8; empty_len]);
        debug_assert_eq!(frame.len(), kind.frame_len());
        reed_solomon::write_parity(&mut frame).expect("frame has a codeword length");

        let (geo, v) = gps_pos.geodetic();
        let telemetry = Telemetry {
            frame: self.counter,
            serial: self.params.serial.clone(),
            utc_ns,
            gps_time,
            lat_deg: geo.lat_deg,
            lon_deg: geo.lon_deg,
            alt_m: geo.alt_m,
            vel_east_mps: v[0],
            vel_north_mps: v[1],
            vel_up_mps: v[2],
            temperature_c: cal.temperature_c(&meas).unwrap_or(f64::NAN),
            humidity_pct: cal
                .humidity_pct(&meas, pressure_for_humidity)
                .unwrap_or(f64::NAN),
            pressure_pa: cal.pressure_hpa(&meas).map(|p| p * 100.0),
            battery_v: f64::from(battery_dv) / 10.0,
            satellites: g.satellites,
            in_flight: truth.in_flight,
            descending: truth.descending,
            peak_accel_mps2: None,
            accel_limit_exceeded: None,
        };
        self.counter = self.counter.wrapping_add(1);
        Ok(EncodedFrame {
            bytes: frame,
            telemetry,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::downlink::decoder::Rs41Decoder;

    fn site() -> Geodetic {
        Geodetic {
            lat_deg: 60.0,
            lon_deg: 25.0,
            alt_m: 50.0,
        }
    }

    fn truth(k: i64) -> SondeTruth {
        SondeTruth {
            utc_ns: 1_765_000_000_000_000_000 + k * 1_000_000_000,
            position_enu_m: [2.0 * k as f64, 1.0 * k as f64, 5.0 * k as f64],
            velocity_enu_mps: [2.0, 1.0, 5.0],
            temperature_k: 288.15 - 0.0325 * k as f64,
            pressure_pa: 101_325.0 - 60.0 * k as f64,
            in_flight: true,
            descending: false,
            xdata: Some("ACC,0.3,0".into()),
        }
    }

    #[test]
    fn frames_have_the_standard_layout() {
        let mut enc = Rs41Encoder::new(DownlinkParams::default(), site(), 1).unwrap();
        let f = enc.encode(&truth(0)).unwrap();
        assert_eq!(f.bytes.len(), 320);
        let ids: Vec<u8> = layout::blocks(&f.bytes).iter().map(|b| b.id).collect();
        assert_eq!(ids, [0x79, 0x7A, 0x7C, 0x7D, 0x7B, 0x76]);
        assert!(layout::blocks(&f.bytes).iter().all(|b| b.crc_ok));
        assert_eq!(&f.bytes[0x13E..], [0xEC, 0xC7]);
        assert_eq!(
            &f.on_air()[..8],
            [0x10, 0xB6, 0xCA, 0x11, 0x22, 0x96, 0x12, 0xF8]
        );
        assert_eq!(f.bytes[0x3B + 0x17], 0, "frame 0 carries fragment 0");
    }

    #[test]
    fn extended_frames_carry_xdata_only_when_enabled() {
        let params = DownlinkParams {
            extended_frames: true,
            xdata: true,
            ..DownlinkParams::default()
        };
        let mut enc = Rs41Encoder::new(params, site(), 1).unwrap();
        let f = enc.encode(&truth(0)).unwrap();
        assert_eq!(f.bytes.len(), 518);
        assert_eq!(f.bytes[0x38], 0xF0);
        let mut dec = Rs41Decoder::new();
        let d = dec.decode(&f.bytes).unwrap();
        assert_eq!(d.xdata, ["ACC,0.3,0"]);
        assert_eq!(d.json.unwrap().aux.as_deref(), Some("ACC,0.3,0"));

        let mut plain = Rs41Encoder::new(DownlinkParams::default(), site(), 1).unwrap();
        let d = dec.decode(&plain.encode(&truth(0)).unwrap().bytes).unwrap();
        assert!(d.xdata.is_empty());
    }

    #[test]
    fn counter_cycles_the_fragments_and_battery_sags() {
        let params = DownlinkParams {
            first_frame: 50,
            ..DownlinkParams::default()
        };
        let mut enc = Rs41Encoder::new(params, site(), 1).unwrap();
        let a = enc.encode(&truth(0)).unwrap();
        let b = enc.encode(&truth(1)).unwrap();
        assert_eq!((a.telemetry.frame, b.telemetry.frame), (50, 51));
        assert_eq!((a.bytes[0x3B + 0x17], b.bytes[0x3B + 0x17]), (50, 0));
        let mut late = truth(0);
        late.utc_ns += 3 * 3600 * 1_000_000_000;
        let c = enc.encode(&late).unwrap();
        assert!((a.telemetry.battery_v - 3.0).abs() < 1e-9);
        assert!((c.telemetry.battery_v - 2.7).abs() < 1e-9);
    }

    #[test]
    fn flags_follow_the_flight_phase() {
        let mut enc = Rs41Encoder::new(DownlinkParams::default(), site(), 1).unwrap();
        let mut t = truth(0);
        t.descending = true;
        let f = enc.encode(&t).unwrap();
        let mut dec = Rs41Decoder::new();
        let s = dec.decode(&f.bytes).unwrap().status.unwrap();
        assert_eq!(s.flags & 0b11, 0b11);
    }

    #[test]
    fn same_seed_same_bits_with_noise() {
        let mut params = DownlinkParams::default();
        params.gps.horizontal_sigma_m = 3.0;
        params.ptu.temperature_sigma_k = 0.2;
        let run = |seed| {
            let mut enc = Rs41Encoder::new(params.clone(), site(), seed).unwrap();
            (0..5)
                .map(|k| enc.encode(&truth(k)).unwrap().bytes)
                .collect::<Vec<_>>()
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
    }

    #[test]
    fn non_finite_truth_is_refused_with_its_name() {
        let mut enc = Rs41Encoder::new(DownlinkParams::default(), site(), 1).unwrap();
        let mut t = truth(0);
        t.pressure_pa = f64::NAN;
        let e = enc.encode(&t).unwrap_err();
        assert!(e.to_string().contains("pressure_pa"));
    }
}
