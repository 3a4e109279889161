//! WGS84 geodesy and GPS time for the RS41 GPS blocks, and the simulated GPS receiver.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

/// WGS84 semi-major axis, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// Seconds GPS time runs ahead of UTC (since 2017-01-01).
pub const GPS_MINUS_UTC_S: i64 = 18;
/// The GPS epoch (1980-01-06T00:00:00) in Unix seconds.
pub const GPS_EPOCH_UNIX_S: i64 = 315_964_800;
const WEEK_S: i64 = 604_800;

fn b_m() -> f64 {
    WGS84_A_M * (1.0 - WGS84_F)
}

fn e2() -> f64 {
    WGS84_F * (2.0 - WGS84_F)
}

/// A WGS84 position: latitude and longitude in degrees, ellipsoidal altitude in metres.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Geodetic {
    /// Latitude, degrees north.
    pub lat_deg: f64,
    /// Longitude, degrees east.
    pub lon_deg: f64,
    /// Height above the WGS84 ellipsoid, m.
    pub alt_m: f64,
}

/// ECEF coordinates (m) of a geodetic position.
pub fn geodetic_to_ecef(g: Geodetic) -> [f64; 3] {
    let (sl, cl) = g.lat_deg.to_radians().sin_cos();
    let (so, co) = g.lon_deg.to_radians().sin_cos();
    let n = WGS84_A_M / (1.0 - e2() * sl * sl).sqrt();
    [
        (n + g.alt_m) * cl * co,
        (n + g.alt_m) * cl * so,
        (n * (1.0 - e2()) + g.alt_m) * sl,
    ]
}

/// Geodetic position of ECEF coordinates (m) by Bowring's closed form, the method RS41
/// decoders use (sub-millimetre in the troposphere and stratosphere).
pub fn ecef_to_geodetic(x: [f64; 3]) -> Geodetic {
    let a = WGS84_A_M;
    let b = b_m();
    let e2 = e2();
    let ep2 = (a * a - b * b) / (b * b);
    let p = x[0].hypot(x[1]);
    let theta = (x[2] * a).atan2(p * b);
    let (st, ct) = theta.sin_cos();
    let phi = (x[2] + ep2 * b * st * st * st).atan2(p - e2 * a * ct * ct * ct);
    let sp = phi.sin();
    let n = a / (1.0 - e2 * sp * sp).sqrt();
    Geodetic {
        lat_deg: phi.to_degrees(),
        lon_deg: x[1].atan2(x[0]).to_degrees(),
        alt_m: p / phi.cos() - n,
    }
}

/// Rotates an ECEF vector into east/north/up at the given latitude and longitude.
pub fn ecef_to_enu(v: [f64; 3], lat_deg: f64, lon_deg: f64) -> [f64; 3] {
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (so, co) = lon_deg.to_radians().sin_cos();
    [
        -so * v[0] + co * v[1],
        -sl * co * v[0] - sl * so * v[1] + cl * v[2],
        cl * co * v[0] + cl * so * v[1] + sl * v[2],
    ]
}

/// Rotates an east/north/up vector at the given latitude and longitude into ECEF.
pub fn enu_to_ecef(v: [f64; 3], lat_deg: f64, lon_deg: f64) -> [f64; 3] {
    let (sl, cl) = lat_deg.to_radians().sin_cos();
    let (so, co) = lon_deg.to_radians().sin_cos();
    [
        -so * v[0] - sl * co * v[1] + cl * co * v[2],
        co * v[0] - sl * so * v[1] + cl * so * v[2],
        cl * v[1] + sl * v[2],
    ]
}

/// Maps the flight model's local east/north/up offsets from the launch site onto the
/// ellipsoid. The flight model treats `up` as height above the site, so the mapping keeps
/// altitude = site altitude + up and turns east/north into arc lengths at the site's radii of
/// curvature (a tangent plane would lift a sonde 200 m off the ground after 50 km of drift).
pub fn local_to_geodetic(site: Geodetic, enu_m: [f64; 3]) -> Geodetic {
    let sl = site.lat_deg.to_radians().sin();
    let w = (1.0 - e2() * sl * sl).sqrt();
    let n = WGS84_A_M / w;
    let m = WGS84_A_M * (1.0 - e2()) / (w * w * w);
    let lat = site.lat_deg + (enu_m[1] / (m + site.alt_m)).to_degrees();
    let lon = site.lon_deg
        + (enu_m[0] / ((n + site.alt_m) * site.lat_deg.to_radians().cos())).to_degrees();
    Geodetic {
        lat_deg: lat,
        lon_deg: (lon + 540.0).rem_euclid(360.0) - 180.0,
        alt_m: site.alt_m + enu_m[2],
    }
}

/// Horizontal speed (m/s), heading (degrees clockwise from north, 0..360) and vertical speed
/// (m/s) of an east/north/up velocity.
pub fn speed_heading(v_enu: [f64; 3]) -> (f64, f64, f64) {
    let vh = v_enu[0].hypot(v_enu[1]);
    let heading = v_enu[0].atan2(v_enu[1]).to_degrees().rem_euclid(360.0);
    (vh, heading, v_enu[2])
}

/// GPS week number (continuous, not modulo 1024) and time of week.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct GpsTime {
    /// Weeks since 1980-01-06.
    pub week: u16,
    /// Milliseconds into the week.
    pub tow_ms: u32,
}

impl GpsTime {
    /// GPS time of a UTC instant given in nanoseconds since the Unix epoch, rounded to the
    /// millisecond.
    pub fn from_utc_ns(utc_ns: i64) -> GpsTime {
        let gps_ms = (utc_ns.div_euclid(1_000_000)
            + i64::from(utc_ns.rem_euclid(1_000_000) >= 500_000))
            + (GPS_MINUS_UTC_S - GPS_EPOCH_UNIX_S) * 1000;
        let week = gps_ms.div_euclid(WEEK_S * 1000);
        GpsTime {
            week: week.clamp(0, i64::from(u16::MAX)) as u16,
            tow_ms: gps_ms.rem_euclid(WEEK_S * 1000) as u32,
        }
    }

    /// Milliseconds since the Unix epoch of the GPS clock reading (no leap-second removal).
    pub fn gps_clock_unix_ms(self) -> i64 {
        GPS_EPOCH_UNIX_S * 1000 + i64::from(self.week) * WEEK_S * 1000 + i64::from(self.tow_ms)
    }

    /// The GPS clock reading in ISO 8601 with milliseconds, as decoders print it with
    /// `ref_datetime: "GPS"`: e.g. `2015-08-02T11:59:26.000Z`.
    pub fn iso(self) -> String {
        iso_from_unix_ms(self.gps_clock_unix_ms())
    }
}

/// Civil date (year, month, day) of a count of days since 1970-01-01 in the proleptic
/// Gregorian calendar (eras of 400 years, March-based years).
fn civil_from_days(days: i64) -> (i64, u32, u32) {
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let month = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let year = yoe + era * 400 + i64::from(month <= 2);
    (year, month, day)
}

/// `YYYY-MM-DDTHH:MM:SS.mmmZ` of milliseconds since the Unix epoch.
pub fn iso_from_unix_ms(ms: i64) -> String {
    let days = ms.div_euclid(86_400_000);
    let in_day = ms.rem_euclid(86_400_000);
    let (y, mo, d) = civil_from_days(days);
    format!(
        "{y:04}-{mo:02}-{d:02}T{:02}:{:02}:{:02}.{:03}Z",
        in_day / 3_600_000,
        in_day / 60_000 % 60,
        in_day / 1000 % 60,
        in_day % 1000
    )
}

/// `HH:MM:SS` of a UTC instant in nanoseconds since the Unix epoch.
pub fn hms_from_unix_ns(ns: i64) -> String {
    let s = ns.div_euclid(1_000_000_000).rem_euclid(86_400);
    format!("{:02}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
}

/// Configuration of the simulated GPS receiver.
#[derive(Debug, Clone, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpsParams {
    /// Standard deviation of the horizontal position noise per axis, m (default `0.0`: off).
    pub horizontal_sigma_m: f64,
    /// Standard deviation of the vertical position noise, m (default `0.0`: off).
    pub vertical_sigma_m: f64,
    /// Standard deviation of the velocity noise per axis, m/s (default `0.0`: off).
    pub velocity_sigma_mps: f64,
    /// Satellites used in the fix, 0..=12 (default `10`; ground stations drop fixes below 4).
    pub satellites: u8,
    /// Position dilution of precision (default `1.5`; sent in steps of 0.1).
    pub pdop: f64,
    /// Reported speed accuracy, m/s (default `0.3`; sent in steps of 0.1 m/s).
    pub speed_accuracy_mps: f64,
    /// Let satellites rise and set (default `true`): the count used dips by up to 3 below
    /// `satellites` (never under 5) over minutes, and pDOP grows as √(satellites/used).
    pub satellites_vary: bool,
}

impl GpsParams {
    /// Satellites used and pDOP `elapsed_s` after the first fix. Deterministic in time: two
    /// slow incommensurate cycles stand for the sky's geometry changing.
    pub fn constellation(&self, elapsed_s: f64) -> (u8, f64) {
        if !self.satellites_vary || self.satellites <= 5 {
            return (self.satellites, self.pdop);
        }
        let tau = std::f64::consts::TAU;
        let wave = (tau * elapsed_s / 1100.0).sin() * (tau * elapsed_s / 370.0 + 0.7).cos();
        let dips = (1.5 + 1.5 * wave).round().clamp(0.0, 3.0) as u8;
        let used = self.satellites.saturating_sub(dips).max(5);
        let pdop = self.pdop * (f64::from(self.satellites) / f64::from(used)).sqrt();
        (used, pdop)
    }
}

impl Default for GpsParams {
    fn default() -> Self {
        GpsParams {
            horizontal_sigma_m: 0.0,
            vertical_sigma_m: 0.0,
            velocity_sigma_mps: 0.0,
            satellites: 10,
            pdop: 1.5,
            speed_accuracy_mps: 0.3,
            satellites_vary: true,
        }
    }
}

/// Standard normal deviate by Box–Muller from two uniform draws.
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// What the simulated receiver puts into GPSPOS: ECEF position in cm and velocity in cm/s.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EcefFix {
    /// ECEF X, Y, Z, cm.
    pub position_cm: [i32; 3],
    /// ECEF velocity, cm/s (saturates at ±327.67 m/s).
    pub velocity_cmps: [i16; 3],
}

/// The receiver's fix of the true geodetic position and local east/north/up velocity, with
/// seeded noise, quantised to the frame's units.
pub fn measure_fix(
    params: &GpsParams,
    truth: Geodetic,
    velocity_enu_mps: [f64; 3],
    rng: &mut ChaCha8Rng,
) -> EcefFix {
    let mut noisy = truth;
    let mut v = velocity_enu_mps;
    if params.horizontal_sigma_m > 0.0 || params.vertical_sigma_m > 0.0 {
        let de = params.horizontal_sigma_m * standard_normal(rng);
        let dn = params.horizontal_sigma_m * standard_normal(rng);
        let du = params.vertical_sigma_m * standard_normal(rng);
        noisy = local_to_geodetic(truth, [de, dn, du]);
    }
    if params.velocity_sigma_mps > 0.0 {
        for c in &mut v {
            *c += params.velocity_sigma_mps * standard_normal(rng);
        }
    }
    let x = geodetic_to_ecef(noisy);
    let ve = enu_to_ecef(v, noisy.lat_deg, noisy.lon_deg);
    EcefFix {
        position_cm: x.map(|c| (c * 100.0).round() as i32),
        velocity_cmps: ve.map(|c| (c * 100.0).round().clamp(-32767.0, 32767.0) as i16),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geodetic_ecef_round_trip_is_sub_millimetre() {
        for &(lat, lon, alt) in &[
            (46.0, 16.3, 14_000.0),
            (-34.95, 138.52, 3.0),
            (60.2, 24.9, 35_000.0),
            (0.1, -179.9, 0.0),
        ] {
            let g = Geodetic {
                lat_deg: lat,
                lon_deg: lon,
                alt_m: alt,
            };
            let back = ecef_to_geodetic(geodetic_to_ecef(g));
            assert!((back.lat_deg - lat).abs() < 1e-9, "{back:?}");
            assert!((back.lon_deg - lon).abs() < 1e-9, "{back:?}");
            assert!((back.alt_m - alt).abs() < 1e-3, "{back:?}");
        }
    }

    #[test]
    fn enu_rotation_round_trips_and_up_points_outward() {
        let v = [3.0, -4.0, 5.0];
        let e = enu_to_ecef(v, 46.0, 16.0);
        let back = ecef_to_enu(e, 46.0, 16.0);
        for k in 0..3 {
            assert!((back[k] - v[k]).abs() < 1e-12);
        }
        let x = geodetic_to_ecef(Geodetic {
            lat_deg: 46.0,
            lon_deg: 16.0,
            alt_m: 0.0,
        });
        let up = enu_to_ecef([0.0, 0.0, 1.0], 46.0, 16.0);
        assert!(x.iter().zip(up).map(|(a, b)| a * b).sum::<f64>() > 0.0);
    }

    #[test]
    fn gps_time_of_a_known_instant() {
        // 2015-08-02T11:59:08Z UTC is GPS week 1856; GPS clock reads 11:59:26 (17 s then,
        // 18 s in the constant here, so the test pins the constant, not history).
        let utc_ns = 1_438_516_748_000_000_000i64;
        let t = GpsTime::from_utc_ns(utc_ns);
        assert_eq!(t.week, 1856);
        assert_eq!(t.iso(), "2015-08-02T11:59:26.000Z");
        // The real frame of that second carries time of week 0x0292A930 ms (a Sunday).
        assert_eq!(t.tow_ms, 0x0292_A930);
    }

    #[test]
    fn receiver_noise_has_the_configured_spread() {
        use rand::SeedableRng;
        let params = GpsParams {
            horizontal_sigma_m: 3.0,
            vertical_sigma_m: 5.0,
            velocity_sigma_mps: 0.2,
            ..GpsParams::default()
        };
        let truth = Geodetic {
            lat_deg: 45.0,
            lon_deg: 7.0,
            alt_m: 1000.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 4000;
        let (mut se, mut su, mut sv) = (0.0, 0.0, 0.0);
        let x0 = geodetic_to_ecef(truth);
        for _ in 0..n {
            let fix = measure_fix(&params, truth, [0.0; 3], &mut rng);
            let x = fix.position_cm.map(|c| f64::from(c) / 100.0);
            let d = ecef_to_enu([x[0] - x0[0], x[1] - x0[1], x[2] - x0[2]], 45.0, 7.0);
            let v = ecef_to_enu(fix.velocity_cmps.map(|c| f64::from(c) / 100.0), 45.0, 7.0);
            se += d[0] * d[0];
            su += d[2] * d[2];
            sv += v[1] * v[1];
        }
        let rms = |s: f64| (s / f64::from(n)).sqrt();
        assert!((rms(se) - 3.0).abs() < 0.15, "east {}", rms(se));
        assert!((rms(su) - 5.0).abs() < 0.25, "up {}", rms(su));
        assert!((rms(sv) - 0.2).abs() < 0.01, "v north {}", rms(sv));
    }

    #[test]
    fn local_offsets_move_the_right_way() {
        let site = Geodetic {
            lat_deg: 46.0,
            lon_deg: 16.0,
            alt_m: 100.0,
        };
        let g = local_to_geodetic(site, [1000.0, 2000.0, 500.0]);
        assert!(g.lon_deg > 16.0 && g.lat_deg > 46.0);
        assert_eq!(g.alt_m, 600.0);
        // 1 km north is about 0.009 degrees.
        assert!(((g.lat_deg - 46.0) - 0.018).abs() < 0.0005);
    }
}
