//! The radio link from the sonde to ground stations: geometry (distance, elevation, radio
//! horizon over a 4/3 Earth), free-space path loss, received power, noise and SNR per frame
//! and station, and what a receiver makes of a frame at that SNR (clean, bytes corrupted for
//! the Reed–Solomon code to repair, or lost). Pure: the byte errors come from a seeded RNG.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::downlink::decoder::Rs41Decoder;
use crate::downlink::gps::{Geodetic, geodetic_to_ecef};

/// Speed of light, m/s.
const C_MPS: f64 = 299_792_458.0;
/// Mean Earth radius for the horizon, m.
pub const EARTH_RADIUS_M: f64 = 6_371_000.0;
/// Effective Earth radius factor of the standard atmosphere's refraction.
pub const K_FACTOR: f64 = 4.0 / 3.0;
/// Thermal noise density at 290 K, dBm/Hz.
const THERMAL_DBM_PER_HZ: f64 = -174.0;
/// RS41 bit rate, bit/s.
const BIT_RATE: f64 = 4800.0;

/// One ground station (an entry of `link.stations`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GroundStation {
    /// Name, as the station's PAYLOAD_SUMMARY carries it (default `station`).
    pub name: String,
    /// Latitude, degrees (WGS84; default `0.0`).
    pub latitude_deg: f64,
    /// Longitude, degrees (default `0.0`).
    pub longitude_deg: f64,
    /// Ground height at the station, m, ellipsoidal like the launch site's (default `0.0`).
    pub altitude_m: f64,
    /// Antenna height above the ground, m (default `10.0`).
    pub antenna_height_m: f64,
    /// Receive antenna gain, dBi (default `2.15`: a dipole).
    pub antenna_gain_dbi: f64,
    /// Receiver noise figure including cable losses, dB (default `6.0`).
    pub noise_figure_db: f64,
    /// Receiver noise bandwidth, Hz (default `10000`).
    pub bandwidth_hz: f64,
}

impl Default for GroundStation {
    fn default() -> Self {
        GroundStation {
            name: "station".into(),
            latitude_deg: 0.0,
            longitude_deg: 0.0,
            altitude_m: 0.0,
            antenna_height_m: 10.0,
            antenna_gain_dbi: 2.15,
            noise_figure_db: 6.0,
            bandwidth_hz: 10_000.0,
        }
    }
}

/// The `link` section of a launch config.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkParams {
    /// Ground stations (default none: every frame reaches every feed, as without a link).
    pub stations: Vec<GroundStation>,
    /// Sonde EIRP, dBm (default `17.8`: 60 mW).
    pub eirp_dbm: f64,
}

impl Default for LinkParams {
    fn default() -> Self {
        LinkParams {
            stations: Vec::new(),
            eirp_dbm: 17.8,
        }
    }
}

/// A link parameter that cannot be used; names the key and the value.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("link.{key} = {value}: {rule}")]
pub struct LinkError {
    /// Dotted key below `link`.
    pub key: String,
    /// The value.
    pub value: f64,
    /// What it must be.
    pub rule: &'static str,
}

impl LinkParams {
    /// Checks every value; the error names the key and the value.
    pub fn validate(&self) -> Result<(), LinkError> {
        let check = |key: String, value: f64, ok: bool, rule: &'static str| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(LinkError { key, value, rule })
            }
        };
        check("eirp_dbm".into(), self.eirp_dbm, true, "must be finite")?;
        for (i, s) in self.stations.iter().enumerate() {
            let k = |leaf: &str| format!("stations[{i}].{leaf}");
            check(
                k("latitude_deg"),
                s.latitude_deg,
                s.latitude_deg.abs() <= 90.0,
                "must be in -90..=90",
            )?;
            check(
                k("longitude_deg"),
                s.longitude_deg,
                s.longitude_deg.abs() <= 180.0,
                "must be in -180..=180",
            )?;
            check(k("altitude_m"), s.altitude_m, true, "must be finite")?;
            check(
                k("antenna_height_m"),
                s.antenna_height_m,
                s.antenna_height_m >= 0.0,
                "must be >= 0",
            )?;
            check(
                k("antenna_gain_dbi"),
                s.antenna_gain_dbi,
                true,
                "must be finite",
            )?;
            check(
                k("noise_figure_db"),
                s.noise_figure_db,
                s.noise_figure_db >= 0.0,
                "must be >= 0",
            )?;
            check(
                k("bandwidth_hz"),
                s.bandwidth_hz,
                s.bandwidth_hz > 0.0,
                "must be > 0",
            )?;
        }
        Ok(())
    }
}

/// The link figures of one frame at one station.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LinkBudget {
    /// Straight-line distance antenna to sonde, m.
    pub distance_m: f64,
    /// Elevation of the sonde above the station's horizontal plane, degrees.
    pub elevation_deg: f64,
    /// Radio horizon distance for this pair of heights (4/3 Earth), m.
    pub horizon_m: f64,
    /// Whether the sonde is above the radio horizon.
    pub in_view: bool,
    /// Free-space path loss, dB.
    pub path_loss_db: f64,
    /// Received power, dBm (free space; meaningless when not in view).
    pub received_dbm: f64,
    /// Noise power in the receiver bandwidth, dBm.
    pub noise_dbm: f64,
    /// Signal-to-noise ratio, dB (−∞ when not in view).
    pub snr_db: f64,
}

/// Free-space path loss 20·log10(4πd/λ), dB.
pub fn free_space_path_loss_db(distance_m: f64, frequency_hz: f64) -> f64 {
    20.0 * (4.0 * std::f64::consts::PI * distance_m * frequency_hz / C_MPS).log10()
}

/// Radio horizon over a 4/3 Earth for antennas `h1_m` and `h2_m` above the ground:
/// √(2kR·h1) + √(2kR·h2), m.
pub fn radio_horizon_m(h1_m: f64, h2_m: f64) -> f64 {
    let two_kr = 2.0 * K_FACTOR * EARTH_RADIUS_M;
    (two_kr * h1_m.max(0.0)).sqrt() + (two_kr * h2_m.max(0.0)).sqrt()
}

/// Height above the ground at which a sonde at ground distance `distance_m` comes into
/// view of an antenna `h1_m` high (the horizon formula solved for h2), m.
pub fn horizon_height_m(distance_m: f64, h1_m: f64) -> f64 {
    let two_kr = 2.0 * K_FACTOR * EARTH_RADIUS_M;
    let rest = (distance_m - (two_kr * h1_m.max(0.0)).sqrt()).max(0.0);
    rest * rest / two_kr
}

impl GroundStation {
    fn antenna(&self) -> Geodetic {
        Geodetic {
            lat_deg: self.latitude_deg,
            lon_deg: self.longitude_deg,
            alt_m: self.altitude_m + self.antenna_height_m,
        }
    }

    /// Noise power in the receiver bandwidth, dBm.
    pub fn noise_dbm(&self) -> f64 {
        THERMAL_DBM_PER_HZ + 10.0 * self.bandwidth_hz.log10() + self.noise_figure_db
    }

    /// The link budget to a sonde at `sonde` sending `eirp_dbm` on `frequency_hz`. The horizon
    /// takes the sonde's height above the station's ground and the great-circle ground
    /// distance; the path loss the straight-line distance.
    pub fn budget(&self, sonde: Geodetic, eirp_dbm: f64, frequency_hz: f64) -> LinkBudget {
        let a = geodetic_to_ecef(self.antenna());
        let s = geodetic_to_ecef(sonde);
        let d = [s[0] - a[0], s[1] - a[1], s[2] - a[2]];
        let distance_m = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1.0);
        let up = crate::downlink::gps::ecef_to_enu(d, self.latitude_deg, self.longitude_deg)[2];
        let elevation_deg = (up / distance_m).clamp(-1.0, 1.0).asin().to_degrees();
        let ground_m = great_circle_m(
            self.latitude_deg,
            self.longitude_deg,
            sonde.lat_deg,
            sonde.lon_deg,
        );
        let horizon_m = radio_horizon_m(self.antenna_height_m, sonde.alt_m - self.altitude_m);
        let in_view = ground_m <= horizon_m;
        let path_loss_db = free_space_path_loss_db(distance_m, frequency_hz);
        let received_dbm = eirp_dbm + self.antenna_gain_dbi - path_loss_db;
        let noise_dbm = self.noise_dbm();
        LinkBudget {
            distance_m,
            elevation_deg,
            horizon_m,
            in_view,
            path_loss_db,
            received_dbm,
            noise_dbm,
            snr_db: if in_view {
                received_dbm - noise_dbm
            } else {
                f64::NEG_INFINITY
            },
        }
    }
}

/// Great-circle distance on the mean sphere, m (haversine).
pub fn great_circle_m(lat1: f64, lon1: f64, lat2: f64, lon2: f64) -> f64 {
    let (p1, p2) = (lat1.to_radians(), lat2.to_radians());
    let dp = p2 - p1;
    let dl = (lon2 - lon1).to_radians();
    let h = (dp / 2.0).sin().powi(2) + p1.cos() * p2.cos() * (dl / 2.0).sin().powi(2);
    2.0 * EARTH_RADIUS_M * h.sqrt().min(1.0).asin()
}

/// Bit error rate of non-coherent binary FSK at `snr_db` in the receiver bandwidth
/// `bandwidth_hz`: ½·exp(−Eb/N0 / 2), Eb/N0 = SNR·B/Rb.
pub fn fsk_bit_error_rate(snr_db: f64, bandwidth_hz: f64) -> f64 {
    if snr_db == f64::NEG_INFINITY {
        return 0.5;
    }
    let eb_n0 = 10f64.powf(snr_db / 10.0) * bandwidth_hz / BIT_RATE;
    0.5 * (-eb_n0 / 2.0).exp()
}

/// What reached one station of one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Reception {
    /// Below the horizon: no signal at all.
    NotInView,
    /// Heard, with this many on-air bytes received wrong (0: clean). The bytes are the
    /// on-air frame as received; a decoder repairs up to 12 per Reed–Solomon codeword.
    Heard {
        /// On-air bytes as received.
        on_air: Vec<u8>,
        /// Bytes that differ from what was sent.
        byte_errors: usize,
    },
}

/// A station's receiver: turns frames into what it hears, with its own seeded error stream.
#[derive(Debug, Clone)]
pub struct Receiver {
    station: GroundStation,
    rng: ChaCha8Rng,
    /// The station's own decoder, which tells whether what it heard decodes.
    decoder: Rs41Decoder,
}

impl Receiver {
    /// The receiver of `station`, its errors seeded by the run's seed and its index.
    pub fn new(station: GroundStation, seed: u64, index: usize) -> Receiver {
        // A fixed tweak keeps the link's stream apart from other users of the seed.
        let tweak = 0x4C49_4E4B_0000_0000u64 ^ index as u64;
        Receiver {
            station,
            rng: ChaCha8Rng::seed_from_u64(seed ^ tweak),
            decoder: Rs41Decoder::new(),
        }
    }

    /// The station.
    pub fn station(&self) -> &GroundStation {
        &self.station
    }

    /// Receives the on-air bytes of one frame at the link's SNR: each bit flips with the FSK
    /// bit error rate.
    pub fn receive(&mut self, on_air: &[u8], budget: &LinkBudget) -> Reception {
        if !budget.in_view {
            return Reception::NotInView;
        }
        let ber = fsk_bit_error_rate(budget.snr_db, self.station.bandwidth_hz);
        let mut bytes = on_air.to_vec();
        let mut byte_errors = 0;
        // Per byte first (one draw for the common clean byte), then which bits.
        let p_byte = 1.0 - (1.0 - ber).powi(8);
        for b in &mut bytes {
            if p_byte > 0.0 && self.rng.random::<f64>() < p_byte {
                let mut mask = 0u8;
                while mask == 0 {
                    for k in 0..8 {
                        if self.rng.random::<f64>() < ber.max(1.0 / 8.0) {
                            mask |= 1 << k;
                        }
                    }
                }
                *b ^= mask;
                byte_errors += 1;
            }
        }
        Reception::Heard {
            on_air: bytes,
            byte_errors,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_loss_at_403_mhz_and_100_km_is_the_reference_figure() {
        let l = free_space_path_loss_db(100_000.0, 403e6);
        assert!((l - 124.5).abs() < 0.1, "{l}");
    }

    #[test]
    fn horizon_formula_and_its_inverse_agree() {
        let d = radio_horizon_m(10.0, 3000.0);
        assert!((horizon_height_m(d, 10.0) - 3000.0).abs() < 1e-6);
        // About 4.12 km per √m for both heights.
        assert!((radio_horizon_m(1.0, 0.0) - 4122.0).abs() < 5.0);
    }

    #[test]
    fn a_clean_signal_has_no_errors_and_a_weak_one_many() {
        let st = GroundStation::default();
        assert!(fsk_bit_error_rate(30.0, st.bandwidth_hz) < 1e-30);
        assert!(fsk_bit_error_rate(-3.0, st.bandwidth_hz) > 0.1);
    }
}

/// One frame as one station got it.
#[derive(Debug, Clone, PartialEq)]
pub struct StationFrame {
    /// The station's name.
    pub station: String,
    /// The link figures.
    pub budget: LinkBudget,
    /// What the receiver heard.
    pub reception: Reception,
    /// Whether the station's decoder decoded it (Reed–Solomon repaired any byte errors).
    pub decoded: bool,
}

/// One station's link figures at one instant (a state sample: no frame on the air).
#[derive(Debug, Clone, PartialEq)]
pub struct StationBudget {
    /// The station's name.
    pub station: String,
    /// The link figures.
    pub budget: LinkBudget,
}

/// Every configured station's receiver for one sonde.
#[derive(Debug, Clone)]
pub struct Link {
    receivers: Vec<Receiver>,
    site: Geodetic,
    eirp_dbm: f64,
    frequency_hz: f64,
}

impl Link {
    /// The link of a sonde launched at `site` sending on `frequency_hz`; `None` without
    /// stations.
    pub fn new(params: &LinkParams, site: Geodetic, frequency_hz: f64, seed: u64) -> Option<Link> {
        (!params.stations.is_empty()).then(|| Link {
            receivers: params
                .stations
                .iter()
                .enumerate()
                .map(|(i, s)| Receiver::new(s.clone(), seed, i))
                .collect(),
            site,
            eirp_dbm: params.eirp_dbm,
            frequency_hz,
        })
    }

    /// The stations, in config order.
    pub fn stations(&self) -> impl Iterator<Item = &GroundStation> {
        self.receivers.iter().map(Receiver::station)
    }

    /// One frame (descrambled bytes, sonde at `position_enu_m` from the launch site) at every
    /// station, in config order.
    pub fn receive(&mut self, frame: &[u8], position_enu_m: [f64; 3]) -> Vec<StationFrame> {
        let sonde = crate::downlink::gps::local_to_geodetic(self.site, position_enu_m);
        let on_air = crate::downlink::scramble::scrambled(frame);
        self.receivers
            .iter_mut()
            .map(|r| {
                let budget = r.station.budget(sonde, self.eirp_dbm, self.frequency_hz);
                let reception = r.receive(&on_air, &budget);
                let decoded = match &reception {
                    Reception::Heard { on_air, .. } => r.decoder.decode_on_air(on_air).is_ok(),
                    Reception::NotInView => false,
                };
                StationFrame {
                    station: r.station.name.clone(),
                    budget,
                    reception,
                    decoded,
                }
            })
            .collect()
    }

    /// Every station's link figures with the sonde at `position_enu_m`, in config order.
    pub fn budgets(&self, position_enu_m: [f64; 3]) -> Vec<StationBudget> {
        let sonde = crate::downlink::gps::local_to_geodetic(self.site, position_enu_m);
        self.receivers
            .iter()
            .map(|r| StationBudget {
                station: r.station.name.clone(),
                budget: r.station.budget(sonde, self.eirp_dbm, self.frequency_hz),
            })
            .collect()
    }
}

/// What became of one frame at one station.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Below the horizon: nothing heard.
    NotInView,
    /// Heard without a byte error.
    Clean,
    /// Heard with byte errors that Reed–Solomon repaired.
    Repaired,
    /// Heard, but too damaged to decode.
    Undecodable,
}

impl Outcome {
    /// Whether the station decoded the frame.
    pub fn decoded(self) -> bool {
        matches!(self, Outcome::Clean | Outcome::Repaired)
    }
}

impl StationFrame {
    /// What became of the frame.
    pub fn outcome(&self) -> Outcome {
        match (&self.reception, self.decoded) {
            (Reception::NotInView, _) => Outcome::NotInView,
            (Reception::Heard { byte_errors: 0, .. }, true) => Outcome::Clean,
            (Reception::Heard { .. }, true) => Outcome::Repaired,
            (Reception::Heard { .. }, false) => Outcome::Undecodable,
        }
    }
}

/// Running count of one station's frames, for the end-of-run report.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StationTally {
    /// Frames with no byte error.
    pub clean: u64,
    /// Frames with byte errors that still decoded.
    pub repaired: u64,
    /// Frames heard but not decodable.
    pub undecodable: u64,
    /// Frames below the horizon.
    pub not_in_view: u64,
    /// Simulation time of the last frame that decoded, s.
    pub last_decoded_t_s: Option<f64>,
    /// Simulation time of the first frame lost after the last decoded one, s.
    pub lost_since_t_s: Option<f64>,
}

impl StationTally {
    /// Counts one frame at simulation time `t_s`.
    pub fn count(&mut self, t_s: f64, outcome: Outcome) {
        match outcome {
            Outcome::NotInView => self.not_in_view += 1,
            Outcome::Clean => self.clean += 1,
            Outcome::Repaired => self.repaired += 1,
            Outcome::Undecodable => self.undecodable += 1,
        }
        if outcome.decoded() {
            self.last_decoded_t_s = Some(t_s);
            self.lost_since_t_s = None;
        } else if self.lost_since_t_s.is_none() {
            self.lost_since_t_s = Some(t_s);
        }
    }

    /// Frames lost (not decodable or not in view).
    pub fn lost(&self) -> u64 {
        self.undecodable + self.not_in_view
    }

    /// The end-of-run line of station `name`.
    pub fn describe(&self, name: &str) -> String {
        format!(
            "station {name}: {} frames clean, {} repaired by Reed-Solomon, {} lost ({} undecodable, {} below the horizon){}",
            self.clean,
            self.repaired,
            self.lost(),
            self.undecodable,
            self.not_in_view,
            self.lost_since_t_s
                .map(|t| format!("; lost the sonde at t = {t:.0} s"))
                .unwrap_or_default()
        )
    }
}
